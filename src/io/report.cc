#include "io/report.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cotrans/version.h"
#include "io/atomic_file.h"

namespace cotrans::io {

namespace {
namespace fs = std::filesystem;

constexpr const char* kMarker = "__COTRANS_RUN_DATA__";
constexpr const char* kTemplateName = "report-template.html";

bool slurp(const fs::path& p, std::string* out) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  std::ostringstream ss;
  ss << in.rdbuf();
  *out = ss.str();
  return true;
}

// JSON text, pure ASCII (non-ASCII as \u escapes, invalid UTF-8 replaced): an all-ASCII page
// takes the browser's fast decoding path (report/build.mjs keeps the template ASCII too).
template <class Json>
std::string ascii_dump(const Json& j) {
  return j.dump(-1, ' ', /*ensure_ascii=*/true, nlohmann::json::error_handler_t::replace);
}

// JSON text of a string (quotes and escapes), via nlohmann for correctness.
std::string quoted(const std::string& s) { return ascii_dump(nlohmann::json(s)); }

// The executable's folder (/proc/self/exe), or "" when unknown.
fs::path executable_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

}  // namespace

std::vector<std::string> template_candidates(const std::string& file_name, const char* env_var,
                                             const char* build_path) {
  std::vector<std::string> c;
  if (const char* env = env_var ? std::getenv(env_var) : nullptr; env && *env) c.emplace_back(env);
  if (const fs::path exe = executable_dir(); !exe.empty())
    c.push_back((exe.parent_path() / "share" / "cotrans" / file_name).string());
  if (build_path && *build_path) c.emplace_back(build_path);
#ifdef COTRANS_INSTALL_DATADIR
  c.push_back((fs::path(COTRANS_INSTALL_DATADIR) / file_name).string());
#endif
  return c;
}

std::vector<std::string> report_template_candidates() {
#ifdef COTRANS_REPORT_TEMPLATE_BUILD
  const char* build = COTRANS_REPORT_TEMPLATE_BUILD;
#else
  const char* build = nullptr;
#endif
  return template_candidates(kTemplateName, "COTRANS_REPORT_TEMPLATE", build);
}

std::string script_safe(std::string_view json_text) {
  // No '<' in the inlined text: it could only be inside a JSON string, where \u003c is equal.
  std::string safe;
  safe.reserve(json_text.size() + json_text.size() / 64);
  for (char ch : json_text) {
    if (ch == '<')
      safe += "\\u003c";
    else
      safe += ch;
  }
  return safe;
}

std::string find_report_template() {
  std::error_code ec;
  for (const auto& p : report_template_candidates())
    if (fs::is_regular_file(p, ec)) return p;
  return {};
}

std::vector<std::size_t> display_rows(std::size_t rows, std::size_t max_samples) {
  std::vector<std::size_t> out;
  if (rows == 0) return out;
  max_samples = std::max<std::size_t>(max_samples, 2);
  // k rows apart plus the last: ceil((rows - 1) / k) + 1 <= max_samples.
  const std::size_t stride = rows <= max_samples ? 1 : (rows - 2) / (max_samples - 1) + 1;
  for (std::size_t r = 0; r < rows; r += stride) out.push_back(r);
  if (out.back() != rows - 1) out.push_back(rows - 1);
  return out;
}

std::string report_data_json(const CsvTable& table, const std::string& summary_json,
                             std::size_t max_samples, std::string* warning) {
  const std::vector<std::size_t> shown = display_rows(table.lines.size(), max_samples);
  const std::size_t stride = shown.size() >= 2 ? shown[1] - shown[0] : 1;
  const std::size_t cols = table.columns.size();

  std::string summary = "null";
  if (!summary_json.empty()) {
    const auto j = nlohmann::ordered_json::parse(summary_json, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) {
      if (warning) *warning = "summary.json is not valid JSON; the report shows no summary";
    } else {
      summary = ascii_dump(j);
    }
  }

  std::string s;
  s.reserve(64 + summary.size() + cols * (shown.size() * 11 + 32));
  auto out = std::back_inserter(s);
  fmt::format_to(out, R"({{"format":"cotrans-report-data","version":1,"generator":{},)",
                 quoted(fmt::format("cotrans {}", kVersion)));
  s += "\"summary\":";
  s += summary;
  s += ",\"columns\":[";
  for (std::size_t c = 0; c < cols; ++c) {
    if (c) s += ',';
    s += quoted(table.columns[c]);
  }
  s += "],\"series\":{";
  for (std::size_t c = 0; c < cols; ++c) {
    if (c) s += ',';
    s += quoted(table.columns[c]);
    s += ":[";
    for (std::size_t k = 0; k < shown.size(); ++k) {
      if (k) s += ',';
      const double v = table.values[shown[k] * cols + c];
      // Six significant digits are plenty on screen; JSON has no NaN/Inf, so null.
      if (std::isfinite(v))
        fmt::format_to(out, "{:.6g}", v);
      else
        s += "null";
    }
    s += ']';
  }
  fmt::format_to(out, R"(}},"decimation":{{"stride":{},"source_rows":{},"shown_rows":{}}}}})",
                 stride, table.lines.size(), shown.size());

  return script_safe(s);
}

bool write_report(const std::string& dir, const ReportOptions& options, std::string* message) {
  std::string note;
  auto done = [&](bool ok, const std::string& m) {
    if (message) *message = m;
    return ok;
  };

  const std::string tpl_path =
      options.template_path.empty() ? find_report_template() : options.template_path;
  std::string tpl;
  if (tpl_path.empty() || !slurp(tpl_path, &tpl)) {
    std::string where;
    for (const auto& c : options.template_path.empty() ? report_template_candidates()
                                                       : std::vector<std::string>{tpl_path})
      where += fmt::format("\n  {}", c);
    return done(false,
                fmt::format("report.html not written: the report template ({}) was not found; "
                            "it is built by CMake when node and npm are installed "
                            "(scripts/install-deps.sh). Looked in:{}",
                            kTemplateName, where));
  }
  const std::size_t at = tpl.find(kMarker);
  if (at == std::string::npos || tpl.find(kMarker, at + 1) != std::string::npos)
    return done(false,
                fmt::format("report.html not written: {} does not hold exactly one {} marker",
                            tpl_path, kMarker));

  const fs::path d(dir);
  CsvTable table;
  if (auto err = read_csv((d / "trajectory.csv").string(), table, /*allow_non_finite=*/true))
    return done(false, fmt::format("report.html not written: {}", err->to_string()));

  std::string summary;
  if (!slurp(d / "summary.json", &summary))
    note = "summary.json not found; the report shows no summary";
  std::string warning;
  const std::string data = report_data_json(table, summary, options.max_samples, &warning);
  if (!warning.empty()) note = warning;

  std::string html;
  html.reserve(tpl.size() + data.size());
  html.append(tpl, 0, at).append(data).append(tpl, at + std::string(kMarker).size());
  std::string err;
  if (!write_file_atomic((d / "report.html").string(), html, &err))
    return done(false, fmt::format("report.html not written: {}", err));
  return done(true, note);
}

}  // namespace cotrans::io
