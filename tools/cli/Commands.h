// The subcommands of the splinevdb CLI: each registers its options and returns the function that
// runs it.
#pragma once

#include <splinevdb/util/Phases.h>

#include <CLI/CLI.hpp>

#include <functional>
#include <type_traits>
#include <utility>

namespace splinevdb {
namespace cli {

/// @brief A subcommand's action, run after a successful parse; returns the exit code.
using Action = std::function<int()>;

/// @brief Registers `convert` on @a app.
Action addConvert(CLI::App& app);
/// @brief Registers `info` on @a app.
Action addInfo(CLI::App& app);
/// @brief Registers `sample` on @a app.
Action addSample(CLI::App& app);
/// @brief Registers `render` on @a app.
Action addRender(CLI::App& app);
/// @brief Registers `bench` on @a app.
Action addBench(CLI::App& app);

/// @brief True when progress should be shown: stderr is a terminal and --quiet was not given.
bool showProgress(bool quiet);

/// @brief The phase clock of this run, started when main() began; "start" holds the time the
/// process took to reach main() (loading its shared libraries).
PhaseClock& runClock();

/// @brief Prints `--stats` phases on stderr: the run clock's laps, then "exit" (the process ends
/// right after, without freeing what it holds), so that they sum to the process's wall time.
void printPhases(const char* title);

/// @brief Keeps @a object alive until the process ends: main() ends with std::_Exit, so its
/// memory goes back to the system with the process instead of being freed block by block.
template <typename T> void keepUntilExit(T&& object)
{
    new std::decay_t<T>(std::forward<T>(object)); // deliberately never deleted
}

} // namespace cli
} // namespace splinevdb
