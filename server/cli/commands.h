#pragma once
// Subcommands of the `magnav` executable. Each takes its own arguments (after the subcommand
// name) and returns the process exit status. One file each, so they can grow independently.
#include <string>
#include <vector>

namespace magnav::cli {

using Args = std::vector<std::string>;

int run_serve(const Args& args);
int run_demo(const Args& args);
int run_tour(const Args& args);
int run_replay(const Args& args);

}  // namespace magnav::cli
