// Helpers shared by the test programs: temporary files, external data, running the CLI.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

namespace testsupport {

/// A fresh empty directory for one test (removed by the next run).
std::string tempDir(const std::string& name);
/// ../shared/data, or "" when absent.
std::string sharedDataDir();
/// Directory of small reference files committed with the tests (tests/data).
std::string testDataDir();
/// Path of the splinevdb CLI built with the tests.
std::string cliPath();
/// /usr/bin/python3 when it can import the given modules (e.g. "numpy,scipy"), else "".
std::string systemPython(const std::string& modules);

/// Result of running a shell command.
struct RunResult {
    int exitCode = -1;
    std::string out;
    std::string err;
};
/// Runs @a command with /bin/sh, capturing stdout and stderr.
RunResult run(const std::string& command, const std::string& stdinText = "");

/// The message of the splinevdb::Error that @a f throws, or "(no error)".
std::string errorOf(const std::function<void()>& f);
/// True if @a s contains @a part.
inline bool contains(const std::string& s, const std::string& part)
{
    return s.find(part) != std::string::npos;
}

/// Non-comment (#), non-empty lines of a text file; a missing file is a test failure.
std::vector<std::string> dataLines(const std::string& path);

/// Reads a whole file ("" if missing).
std::string readFile(const std::string& path);
/// True if the path exists.
bool exists(const std::string& path);
/// The VmFlags line of the mapping holding @a p, from /proc/self/smaps ("" if none holds it).
std::string vmFlagsOf(const void* p);

} // namespace testsupport

/// Skips the test with a message when ../shared/data is absent.
#define SPLINEVDB_REQUIRE_SHARED_DATA(var)                                                         \
    const std::string var = testsupport::sharedDataDir();                                          \
    if (var.empty()) GTEST_SKIP() << "../shared/data is absent (a fresh clone has none): skipped"

/// Skips the test with a message when /usr/bin/python3 lacks the modules.
#define SPLINEVDB_REQUIRE_PYTHON(var, modules)                                                     \
    const std::string var = testsupport::systemPython(modules);                                    \
    if (var.empty()) GTEST_SKIP() << "/usr/bin/python3 with " modules " is not installed: skipped"
