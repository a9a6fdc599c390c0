#pragma once
// DIR/report.html: one self-contained HTML file (summary, interactive time series, 3-D
// replay) that opens offline. The page itself (three.js, uPlot and cotrans' front end,
// report/src/) is bundled at build time into report-template.html; this writer inlines the
// run's data into it as JSON, replacing the template's one __COTRANS_RUN_DATA__ marker:
//   {"format": "cotrans-report-data", "version": 1, "generator": "cotrans X.Y.Z",
//    "summary": <summary.json, verbatim, or null>, "columns": [CSV header],
//    "series": {"<column>": [values at the displayed rows]},
//    "decimation": {"stride": k, "source_rows": n, "shown_rows": m}}
// Rows are decimated for display only (every k-th row, plus the last); trajectory.csv and
// trajectory.mat keep every row. Every '<' in the JSON is written as \u003c so that no text
// of the data can close the <script> element that holds it, and the JSON is pure ASCII
// (non-ASCII as \uXXXX escapes), like the template: the browser decodes an all-ASCII page on
// its fast path.
//
// The template is looked for, in order: ReportOptions::template_path; $COTRANS_REPORT_TEMPLATE;
// <executable>/../share/cotrans/report-template.html (an installed tree); the build tree
// (COTRANS_REPORT_TEMPLATE_BUILD, set by report/CMakeLists.txt); the install prefix
// configured at build time (COTRANS_INSTALL_DATADIR).
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "io/csv.h"

namespace cotrans::io {

struct ReportOptions {
  std::string template_path;       ///< empty: find_report_template()
  std::size_t max_samples = 4000;  ///< at most this many rows per series are inlined
};

/// Where a page template named `file_name` is looked for, in search order (existing or not):
/// $env_var (when set), <executable>/../share/cotrans/file_name, build_path (when non-empty),
/// the install prefix's share/cotrans/file_name.
std::vector<std::string> template_candidates(const std::string& file_name, const char* env_var,
                                             const char* build_path);
/// Where the run report's template is looked for, in search order (existing or not).
std::vector<std::string> report_template_candidates();
/// The first existing candidate, or "" when there is none (report disabled).
std::string find_report_template();

/// The rows shown for a log of `rows` rows: 0, k, 2k, ... and the last row, with the
/// smallest stride k that keeps the count <= max_samples (max_samples >= 2).
std::vector<std::size_t> display_rows(std::size_t rows, std::size_t max_samples);

/// JSON text made safe to inline in a <script> element: every '<' written as \u003c (JSON has
/// '<' only inside strings, where the escape is the same character).
std::string script_safe(std::string_view json_text);

/// The data object described above, as JSON text safe to inline in a <script> element.
/// `summary_json`: the text of summary.json ("" -> null); an unparsable text -> null and
/// *warning says so.
std::string report_data_json(const CsvTable& table, const std::string& summary_json,
                             std::size_t max_samples, std::string* warning = nullptr);

/// Writes dir/report.html from dir/trajectory.csv and dir/summary.json. Returns false with the
/// reason in *message when the template is missing (the report is then disabled: nothing is
/// written) or the log cannot be read; true otherwise, *message then holding any warning.
bool write_report(const std::string& dir, const ReportOptions& options, std::string* message);

}  // namespace cotrans::io
