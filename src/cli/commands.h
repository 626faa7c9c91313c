// The chainshift subcommands. Each registers itself on the CLI11 app; main() only dispatches.
#pragma once

#include <CLI/CLI.hpp>

namespace chainshift::cli {

void register_inspect(CLI::App& app);
void register_match(CLI::App& app);
void register_retarget(CLI::App& app);
void register_bake(CLI::App& app);
#ifdef CHAINSHIFT_WITH_RENDER
void register_preview(CLI::App& app);  // built with the renderer (cmake/render.cmake)
#endif
#ifdef CHAINSHIFT_WITH_VIEW
void register_view(CLI::App& app);  // built with GLFW and Dear ImGui (cmake/view.cmake)
#endif

}  // namespace chainshift::cli
