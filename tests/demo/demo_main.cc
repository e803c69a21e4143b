// demo_runner: `magnav demo` and `magnav tour` without the HTTP server compiled in (same code:
// server/cli/demo.cc and tour.cc), for quick experiments and tests on a slow machine.
#include <cstdio>
#include <string>

#include "server/cli/commands.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: demo_runner demo|tour [options]\n");
    return 2;
  }
  const std::string cmd = argv[1];
  magnav::cli::Args rest(argv + 2, argv + argc);
  if (cmd == "demo") return magnav::cli::run_demo(rest);
  if (cmd == "tour") return magnav::cli::run_tour(rest);
  std::fprintf(stderr, "demo_runner: unknown command '%s'\n", cmd.c_str());
  return 2;
}
