#include "TestSupport.h"

#include <splinevdb/util/Error.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace testsupport {

std::string tempDir(const std::string& name)
{
    const char* base = std::getenv("SPLINEVDB_TMP");
    fs::path root = base ? fs::path(base) : fs::temp_directory_path() / "splinevdb_tests";
    fs::path dir = root / (name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir.string();
}

std::string sharedDataDir()
{
    const char* env = std::getenv("SPLINEVDB_SHARED_DATA");
    fs::path p = env ? fs::path(env) : fs::path(SPLINEVDB_SHARED_DATA_DIR);
    return fs::is_directory(p) ? fs::canonical(p).string() : std::string();
}

std::string testDataDir() { return SPLINEVDB_TEST_DATA_DIR; }
std::string cliPath() { return SPLINEVDB_CLI; }

std::string systemPython(const std::string& modules)
{
    static std::mutex m;
    static std::map<std::string, bool> cache;
    std::lock_guard<std::mutex> lock(m);
    const std::string py = SPLINEVDB_PYTHON;
    if (py.empty() || !fs::exists(py)) return "";
    auto it = cache.find(modules);
    if (it == cache.end()) {
        const std::string cmd = py + " -c 'import " + modules + "' >/dev/null 2>&1";
        it = cache.emplace(modules, std::system(cmd.c_str()) == 0).first;
    }
    return it->second ? py : "";
}

std::string readFile(const std::string& path)
{
    std::ifstream f(path, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

bool exists(const std::string& path) { return fs::exists(path); }

std::vector<std::string> dataLines(const std::string& path)
{
    std::ifstream in(path);
    EXPECT_TRUE(in.good()) << "cannot open " << path;
    std::vector<std::string> lines;
    std::string l;
    while (std::getline(in, l))
        if (!l.empty() && l[0] != '#') lines.push_back(l);
    return lines;
}

std::string errorOf(const std::function<void()>& f)
{
    try {
        f();
    } catch (const splinevdb::Error& e) {
        return e.what();
    }
    return "(no error)";
}

RunResult run(const std::string& command, const std::string& stdinText)
{
    static int counter = 0;
    const std::string dir = tempDir("run" + std::to_string(counter++));
    const std::string in = dir + "/stdin", out = dir + "/stdout", err = dir + "/stderr";
    {
        std::ofstream f(in);
        f << stdinText;
    }
    const std::string full = "(" + command + ") <" + in + " >" + out + " 2>" + err;
    const int status = std::system(full.c_str());
    RunResult r;
    r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    r.out = readFile(out);
    r.err = readFile(err);
    fs::remove_all(dir);
    return r;
}

std::string vmFlagsOf(const void* p)
{
    const auto a = reinterpret_cast<std::uintptr_t>(p);
    std::ifstream f("/proc/self/smaps");
    std::string line;
    bool inside = false;
    while (std::getline(f, line)) {
        unsigned long lo = 0, hi = 0;
        if (std::sscanf(line.c_str(), "%lx-%lx ", &lo, &hi) == 2
            && line.find(':') > line.find(' ')) {
            inside = a >= lo && a < hi;
            continue;
        }
        if (inside && line.rfind("VmFlags:", 0) == 0) return line;
    }
    return "";
}

} // namespace testsupport
