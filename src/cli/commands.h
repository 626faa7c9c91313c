// The chainshift subcommands. Each registers itself on the CLI11 app; main() only dispatches.
#pragma once

#include <CLI/CLI.hpp>

namespace chainshift::cli {

void register_inspect(CLI::App& app);
void register_match(CLI::App& app);
void register_retarget(CLI::App& app);
void register_bake(CLI::App& app);

}  // namespace chainshift::cli
