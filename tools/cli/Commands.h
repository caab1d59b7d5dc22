// The subcommands of the splinevdb CLI: each registers its options and returns the function that runs it.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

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

} // namespace cli
} // namespace splinevdb
