/// @file Progress.h
/// @brief A progress reporter for long operations: percentages on a terminal, and Ctrl-C as a clean
/// cancel.
/// @par Example
/// @code
/// splinevdb::ConsoleProgress::installInterruptHandler();      // Ctrl-C cancels cleanly
/// splinevdb::ConsoleProgress progress(splinevdb::ConsoleProgress::stderrIsTerminal());
/// auto coeffs = splinevdb::buildCoefficients(*grid, {}, &progress); // throws Error when cancelled
/// @endcode
#pragma once

#include <openvdb/util/NullInterrupter.h>

#include <atomic>
#include <mutex>
#include <string>

namespace splinevdb {

/// @brief Prints "name NN%" on stderr when enabled; wasInterrupted() is true after SIGINT, SIGTERM
/// or SIGHUP (see installInterruptHandler()).
class ConsoleProgress : public openvdb::util::NullInterrupter
{
public:
    /// @brief Reports when @a enabled (callers pass e.g. !quiet && isatty(stderr)).
    explicit ConsoleProgress(bool enabled);
    /// @brief True when stderr is a terminal.
    static bool stderrIsTerminal();
    /// @brief Makes SIGINT, SIGTERM and SIGHUP set a flag that wasInterrupted() reports, so work
    /// stops cleanly (a signal that is ignored when this is called stays ignored).
    static void installInterruptHandler();
    /// @brief True after SIGINT, SIGTERM or SIGHUP was received (with the handler installed).
    static bool interruptRequested();
    /// @brief The signal number received (the last one), 0 if none.
    static int interruptSignal();
    /// @brief Test hook: when the environment variable SPLINEVDB_TEST_PAUSE equals @a phase, prints
    /// "splinevdb: paused at PHASE" on stderr and waits (at most 30 s) for an interrupt signal.
    /// Phases: "read" (after the input's header), "build" (after the grid is built), "write" (the
    /// temporary output file written, before it is renamed into place).
    static void pauseForTest(const char* phase);

    /// @brief Starts reporting the operation @a name.
    void start(const char* name = nullptr) override;
    /// @brief Ends the current operation, clearing its line.
    void end() override;
    /// @brief Reports @a percent (when >= 0 and above the last one shown); thread-safe. True when
    /// an interrupt was requested.
    bool wasInterrupted(int percent = -1) override;

private:
    bool mEnabled;
    std::mutex mMutex;
    std::string mName;
    std::atomic<int> mLast{-1};
};

} // namespace splinevdb
