// splinevdb: convert dense volumes to sparse VDB grids, inspect them, and sample them with B-spline
// filters.
#include "Commands.h"

#include <splinevdb/util/Error.h>
#include <splinevdb/util/Heap.h>
#include <splinevdb/util/Progress.h>
#include <splinevdb/Version.h>

#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

namespace splinevdb {
namespace cli {

bool showProgress(bool quiet) { return !quiet && ConsoleProgress::stderrIsTerminal(); }

PhaseClock& runClock()
{
    static PhaseClock* clock = new PhaseClock; // lives until _Exit
    return *clock;
}

void printPhases(const char* title)
{
    PhaseTimes t = runClock().times();
    runClock().lap("report");
    t.add("report", runClock().times().list.back().second);
    t.add("exit", 0.0);
    std::cerr << title << " phases (wall clock; exit frees nothing):\n" << t.table();
}

} // namespace cli
} // namespace splinevdb

namespace {
/// Flushes the standard streams and ends the process without running destructors: the trees a
/// command still holds go back to the system with the address space, not leaf by leaf.
[[noreturn]] void finish(int code)
{
    std::cout.flush();
    std::cerr.flush();
    std::fflush(nullptr);
    std::_Exit(code);
}
} // namespace

int main(int argc, char** argv)
{
    {
        const double before = splinevdb::processSeconds();
        splinevdb::cli::runClock().book("start (to main)", before > 0 ? before : 0.0);
    }
    // A file size limit makes writes fail with EFBIG (reported, temporary file removed) instead of
    // killing us.
    std::signal(SIGXFSZ, SIG_IGN);
    // SIGINT, SIGTERM and SIGHUP set a flag from here on, so that a signal during the argument
    // parsing reaches convert (which stops cleanly); the commands that do not watch the flag get
    // the default back.
    splinevdb::ConsoleProgress::installInterruptHandler();
    // Tree builds touch their memory page by page: huge pages make that a fraction of the faults.
    // SPLINEVDB_NO_HUGE_PAGES=1 keeps the default heap (for memory-tight or long-lived use).
    if (!std::getenv("SPLINEVDB_NO_HUGE_PAGES")) splinevdb::useHugePageHeap();
    CLI::App app{"splinevdb " SPLINEVDB_VERSION
                 ": sparse volume data on OpenVDB with exact cubic B-spline reconstruction"};
    app.name("splinevdb");
    app.set_version_flag("--version", SPLINEVDB_VERSION);
    app.require_subcommand(1);

    const std::vector<std::pair<std::string, splinevdb::cli::Action>> actions{
        {"convert", splinevdb::cli::addConvert(app)},
        {"info", splinevdb::cli::addInfo(app)},
        {"sample", splinevdb::cli::addSample(app)},
        {"render", splinevdb::cli::addRender(app)},
        {"bench", splinevdb::cli::addBench(app)}};

    try {
        app.parse(argc, argv);
    } catch (const CLI::Success& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::cerr << "splinevdb: " << e.what() << " (run 'splinevdb --help' for usage)\n";
        return 2;
    }

    if (!app.got_subcommand("convert") && !app.got_subcommand("bench")) {
        for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
            struct sigaction now {};
            if (::sigaction(sig, nullptr, &now) == 0 && now.sa_handler != SIG_IGN)
                std::signal(sig, SIG_DFL);
        }
        if (const int sig = splinevdb::ConsoleProgress::interruptSignal()) std::raise(sig);
    }
    try {
        for (const auto& kv : actions)
            if (app.got_subcommand(kv.first)) finish(kv.second());
        std::cerr << "splinevdb: no subcommand given (run 'splinevdb --help' for usage)\n";
        return 2;
    } catch (const std::exception& e) {
        // Stopped by SIGINT, SIGTERM or SIGHUP: said so, and the shell's exit status for a death by
        // signal N, 128 + N.
        const int sig = splinevdb::ConsoleProgress::interruptSignal();
        const char* name = sig == SIGINT    ? "SIGINT"
                           : sig == SIGTERM ? "SIGTERM"
                           : sig == SIGHUP  ? "SIGHUP"
                                            : "a signal";
        std::cerr << "splinevdb: " << e.what()
                  << (sig ? std::string(" (interrupted by ") + name + ")" : std::string()) << "\n";
        if (sig) return 128 + sig;
    }
    finish(1);
}
