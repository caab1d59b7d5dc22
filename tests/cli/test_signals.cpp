// SIGINT, SIGTERM and SIGHUP during a real conversion: the run ends with exit 128 + the signal,
// removes its temporary file and leaves an existing output untouched, whatever the phase.
// The phases are reached with the SPLINEVDB_TEST_PAUSE hook (the CLI says "paused at PHASE" and
// waits for the signal), and without it: after a delay, and when the temporary output file appears.
#include "TestSupport.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

/// A float raw volume of n^3 samples: a noisy ball (noise keeps the grid dense, so the write takes
/// a while).
void writeVolume(const std::string& path, int n)
{
    std::vector<float> v(std::size_t(n) * n * n);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> noise(0.0f, 1.0f);
    for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const float r =
                    std::sqrt(float((i - n / 2) * (i - n / 2) + (j - n / 2) * (j - n / 2)
                                    + (k - n / 2) * (k - n / 2)));
                v[std::size_t(i)
                  + std::size_t(n) * (std::size_t(j) + std::size_t(n) * std::size_t(k))] =
                    (r < 0.4f * float(n) ? 100.0f : 1.0f) + noise(rng);
            }
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * 4));
}

std::vector<std::string> tempFiles(const std::string& dir)
{
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().filename().string().find(".tmp-") != std::string::npos)
            out.push_back(e.path().string());
    return out;
}

struct Child {
    pid_t pid = -1;
    int err = -1; // read end of the child's stderr
};

/// Starts the CLI with @a args, SPLINEVDB_TEST_PAUSE=@a pause (unset when empty) and default signal
/// dispositions.
Child spawn(const std::vector<std::string>& args, const std::string& pause)
{
    int fds[2];
    if (::pipe(fds) != 0) return {};
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::dup2(fds[1], 2);
        ::close(fds[0]);
        ::close(fds[1]);
        for (int sig : {SIGINT, SIGTERM, SIGHUP}) std::signal(sig, SIG_DFL);
        sigset_t none;
        sigemptyset(&none);
        ::sigprocmask(SIG_SETMASK, &none, nullptr);
        if (pause.empty())
            ::unsetenv("SPLINEVDB_TEST_PAUSE");
        else
            ::setenv("SPLINEVDB_TEST_PAUSE", pause.c_str(), 1);
        std::vector<char*> argv;
        const std::string cli = testsupport::cliPath();
        argv.push_back(const_cast<char*>(cli.c_str()));
        for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        ::execv(cli.c_str(), argv.data());
        ::_exit(127);
    }
    ::close(fds[1]);
    ::fcntl(fds[0], F_SETFL, O_NONBLOCK);
    return {pid, fds[0]};
}

/// Reads what is available of the child's stderr into @a text, waiting at most @a ms.
void drain(const Child& c, std::string& text, int ms)
{
    pollfd p{c.err, POLLIN, 0};
    if (::poll(&p, 1, ms) <= 0) return;
    char buf[4096];
    ssize_t n;
    while ((n = ::read(c.err, buf, sizeof buf)) > 0) text.append(buf, std::size_t(n));
}

/// Waits for the child; returns its wait status and appends the rest of its stderr to @a text.
int finish(const Child& c, std::string& text)
{
    int status = 0;
    for (int t = 0; t < 60000; t += 10) {
        drain(c, text, 10);
        if (::waitpid(c.pid, &status, WNOHANG) == c.pid) {
            drain(c, text, 0);
            ::close(c.err);
            return status;
        }
    }
    ::kill(c.pid, SIGKILL);
    ::waitpid(c.pid, &status, 0);
    ::close(c.err);
    ADD_FAILURE() << "the run did not end within 60 s of the signal";
    return status;
}

const char* signalName(int sig)
{
    return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGHUP";
}

/// The checks after a run stopped by @a sig.
void expectInterrupted(int status, int sig, const std::string& err, const std::string& dir,
                       const std::string& out, const std::string& old)
{
    ASSERT_TRUE(WIFEXITED(status))
        << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0) << ": " << err;
    EXPECT_EQ(WEXITSTATUS(status), 128 + sig) << err;
    EXPECT_TRUE(testsupport::contains(err, "interrupted")) << err;
    EXPECT_TRUE(tempFiles(dir).empty()) << "temporary file left: " << tempFiles(dir).front();
    EXPECT_EQ(testsupport::readFile(out), old) << "the existing output was changed";
}

} // namespace

TEST(Signals, EachSignalAtEachPhaseLeavesNoTraceAndTheOldOutput)
{
    const std::string dir = testsupport::tempDir("signals_phases");
    const std::string in = dir + "/in.raw", out = dir + "/out.vdb",
                      old = "an older output that must survive\n";
    writeVolume(in, 96);
    const std::vector<std::string> args{
        "convert", "-q", in, out, "--dims", "96,96,96", "--type", "f32", "--coefficients"};
    for (const char* phase : {"read", "build", "write"}) {
        for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
            SCOPED_TRACE(std::string(phase) + " " + signalName(sig));
            std::ofstream(out, std::ios::binary | std::ios::trunc) << old;
            Child c = spawn(args, phase);
            ASSERT_GT(c.pid, 0);
            std::string err;
            const auto t0 = std::chrono::steady_clock::now();
            while (!testsupport::contains(err, std::string("paused at ") + phase)
                   && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
                drain(c, err, 20);
            ASSERT_TRUE(testsupport::contains(err, std::string("paused at ") + phase)) << err;
            if (std::string(phase) == "write") {
                EXPECT_EQ(tempFiles(dir).size(), 1u) << "the temporary file exists while paused";
            }
            ::kill(c.pid, sig);
            const int status = finish(c, err);
            expectInterrupted(status, sig, err, dir, out, old);
        }
    }
    // Without the hook the same run succeeds and replaces the output.
    Child c = spawn(args, "");
    std::string err;
    const int status = finish(c, err);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << err;
    EXPECT_NE(testsupport::readFile(out), old);
    EXPECT_TRUE(tempFiles(dir).empty());
}

TEST(Signals, AtARealMomentOfTheRun)
{
    // No hook: the signal comes after a delay (reading or building) or as soon as the temporary
    // file appears (writing), on a volume large enough that the run lasts well over a second.
    const std::string dir = testsupport::tempDir("signals_timed");
    const std::string in = dir + "/in.raw", out = dir + "/out.vdb", old = "an older output\n";
    writeVolume(in, 200);
    const std::vector<std::string> args{"convert",
                                        "-q",
                                        in,
                                        out,
                                        "--dims",
                                        "200,200,200",
                                        "--type",
                                        "f32",
                                        "--compression",
                                        "none",
                                        "--coefficients"};
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
        // ms after the input is opened (0: while it is read); -1: when the temporary file appears
        for (const int when : {0, 250, -1}) {
            SCOPED_TRACE(std::string(signalName(sig))
                         + (when < 0
                                ? " at the temporary file"
                                : " " + std::to_string(when) + " ms after the input is opened"));
            std::ofstream(out, std::ios::binary | std::ios::trunc) << old;
            Child c = spawn(args, "");
            ASSERT_GT(c.pid, 0);
            std::string err;
            if (when >= 0) {
                // The process is running (past its start-up, which may take a while on a loaded
                // machine) once it holds the input open.
                const std::string fdDir = "/proc/" + std::to_string(c.pid) + "/fd";
                auto opened = [&] {
                    std::error_code ec;
                    for (const auto& e : fs::directory_iterator(fdDir, ec)) {
                        std::error_code ec2;
                        if (fs::read_symlink(e.path(), ec2) == fs::path(in)) return true;
                    }
                    return false;
                };
                const auto t0 = std::chrono::steady_clock::now();
                bool seen = false;
                while (!(seen = opened())
                       && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
                    std::this_thread::sleep_for(std::chrono::microseconds(100));
                ASSERT_TRUE(seen) << "the input was never seen open";
                std::this_thread::sleep_for(std::chrono::milliseconds(when));
            } else {
                const auto t0 = std::chrono::steady_clock::now();
                while (tempFiles(dir).empty()
                       && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
                    std::this_thread::sleep_for(std::chrono::microseconds(200));
                ASSERT_FALSE(tempFiles(dir).empty()) << "no temporary file appeared";
            }
            int status = 0;
            ASSERT_EQ(::waitpid(c.pid, &status, WNOHANG), 0) << "the run ended before the signal";
            ::kill(c.pid, sig);
            status = finish(c, err);
            expectInterrupted(status, sig, err, dir, out, old);
        }
    }
}
