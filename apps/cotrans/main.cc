// cotrans command-line tool (subcommands are added by their layers).
#include <cstdio>

#include "cotrans/version.h"

int main(int argc, char** argv) {
  (void)argc;
  (void)argv;
  std::printf("cotrans %s\n", cotrans::kVersion);
  return 0;
}
