// The sweep page is not part of this build yet: `cotrans sweep` says so and writes every
// other output.
#include "io/sweep_report.h"

namespace cotrans::io {

std::optional<std::string> write_sweep_report(const std::filesystem::path&) {
  return std::string("sweep report not built");
}

}  // namespace cotrans::io
