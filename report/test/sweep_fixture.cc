// Writes a synthetic sweep folder (src/testing/sweep_fixture.h) and its sweep.html, for the
// sweep page's browser test (report/CMakeLists.txt) and for measuring the page by hand:
//   sweep_fixture DIR [MEMBERS] [DONE]
// DONE < MEMBERS writes an interrupted sweep.
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "io/sweep_report.h"
#include "testing/sweep_fixture.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: sweep_fixture DIR [MEMBERS] [DONE]\n");
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  const int count = argc > 2 ? std::atoi(argv[2]) : 400;
  const int done = argc > 3 ? std::atoi(argv[3]) : count;
  if (count <= 0 || done < 0 || done > count) {
    std::fprintf(stderr, "sweep_fixture: MEMBERS must be > 0 and 0 <= DONE <= MEMBERS\n");
    return 2;
  }
  std::filesystem::create_directories(dir);
  cotrans::testing::write_sweep_fixture(dir, count, 7, done);
  if (const auto err = cotrans::io::write_sweep_report(dir)) {
    std::fprintf(stderr, "%s\n", err->c_str());
    return 1;
  }
  std::printf("%s\n", (dir / "sweep.html").string().c_str());
  return 0;
}
