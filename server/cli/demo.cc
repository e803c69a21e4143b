// magnav demo: placeholder until its issue lands; says so instead of pretending.
#include <cstdio>

#include "server/cli/commands.h"

namespace magnav::cli {

int run_demo(const Args&) {
  std::fprintf(stderr, "magnav demo: not implemented yet\n");
  return 2;
}

}  // namespace magnav::cli
