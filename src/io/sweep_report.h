#pragma once
// DIR/sweep.html: the self-contained, offline page of a sweep (`cotrans sweep`): success rate
// with its 95 % Wilson interval, success against each factor, histograms of the worst
// constraint ratio, a scatter of the two most influential factors coloured by verdict, the
// worst members with the command that replays each one, quantiles. The page (report/src/sweep*)
// is bundled at build time into sweep-template.html; this writer inlines DIR/summary.json
// (verbatim) and DIR/members.csv (column by column) into it as JSON, replacing the template's
// one __COTRANS_SWEEP_DATA__ marker:
//   {"format": "cotrans-sweep-data", "version": 1, "generator": "cotrans X.Y.Z",
//    "summary": <summary.json>,
//    "members": {"rows": n, "columns": [members.csv header],
//                "numeric": {"<column>": [value or null (empty cell), ...]},
//                "text": {"<column>": {"values": [distinct cells], "codes": [index, ...]}},
//                "partial_last_line": false}}
// Rows are sorted by member. A column is numeric when every non-empty cell is a number; +-inf
// is written 1e999 / -1e999 (JavaScript reads it as +-Infinity), NaN as null, integers exactly
// and other numbers to 6 significant digits (on screen). Every other column (held, verdict,
// first_violation_family, reason) is dictionary-coded. The text is pure ASCII with no '<',
// like the run report's (src/io/report.h).
//
// The template is looked for like the run report's: $COTRANS_SWEEP_TEMPLATE;
// <executable>/../share/cotrans/sweep-template.html; the build tree
// (COTRANS_SWEEP_TEMPLATE_BUILD, set by report/CMakeLists.txt); the install prefix.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cotrans::io {

/// Cells of a CSV text (RFC 4180: quoted fields may hold commas, quotes as "" and newlines).
struct CsvCells {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;          ///< 1-based file line where each row starts
  bool partial_last_line = false;  ///< the text ended inside a row that was dropped
};

/// Splits `text` into cells. Errors ("FILE:LINE: ..." with the fix) for a row whose field count
/// differs from the header's, or an unterminated quote, except on an unterminated last line
/// (a sweep killed while writing): that row is dropped and partial_last_line set.
std::optional<std::string> parse_csv_cells(std::string_view text, const std::string& source,
                                           CsvCells& out);

/// The data object described above, as JSON text safe to inline in a <script> element.
/// Error (naming the file, line and column) when members.csv lacks the member/held/verdict
/// columns or holds a member index that is not a non-negative integer.
std::optional<std::string> sweep_data_json(const std::string& summary_json, const CsvCells& members,
                                           const std::string& members_source, std::string* out);

/// Where the sweep page's template is looked for, in search order (existing or not).
std::vector<std::string> sweep_template_candidates();

/// Reads dir/summary.json and dir/members.csv and writes dir/sweep.html atomically. Returns
/// the reason when nothing was written (missing or bad input, missing template, write error).
std::optional<std::string> write_sweep_report(const std::filesystem::path& dir);
/// The same with an explicit template file.
std::optional<std::string> write_sweep_report(const std::filesystem::path& dir,
                                              const std::filesystem::path& template_path);

}  // namespace cotrans::io
