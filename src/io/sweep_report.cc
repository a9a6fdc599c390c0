#include "io/sweep_report.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <map>
#include <numeric>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cotrans/version.h"
#include "io/atomic_file.h"
#include "io/report.h"

namespace cotrans::io {

namespace {
namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

constexpr const char* kMarker = "__COTRANS_SWEEP_DATA__";
constexpr const char* kTemplateName = "sweep-template.html";
constexpr const char* kSchema = "cotrans.sweep/1";

std::string ascii_dump(const ojson& j) {
  return j.dump(-1, ' ', /*ensure_ascii=*/true, nlohmann::json::error_handler_t::replace);
}

// A cell as a number: true for a full-field number (surrounding spaces allowed).
bool parse_number(std::string_view cell, double* v) {
  while (!cell.empty() && cell.front() == ' ') cell.remove_prefix(1);
  while (!cell.empty() && cell.back() == ' ') cell.remove_suffix(1);
  if (cell.empty()) return false;
  if (cell.front() == '+') cell.remove_prefix(1);
  const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), *v);
  return r.ec == std::errc() && r.ptr == cell.data() + cell.size();
}

bool blank(std::string_view cell) {
  return std::all_of(cell.begin(), cell.end(), [](char c) { return c == ' '; });
}

// One number of the page's data: integers exactly, others to 6 significant digits on screen.
void append_number(std::string& s, double v) {
  if (std::isnan(v))
    s += "null";
  else if (std::isinf(v))
    s += v > 0 ? "1e999" : "-1e999";
  else if (v == std::floor(v) && std::fabs(v) < 1e15)
    fmt::format_to(std::back_inserter(s), "{:.0f}", v);
  else
    fmt::format_to(std::back_inserter(s), "{:.6g}", v);
}

// Column c as [number or null, ...] in row order `order`; false when a cell is not a number.
bool numeric_column(const CsvCells& m, std::size_t c, const std::vector<std::size_t>& order,
                    std::string& s) {
  std::string col = "[";
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (k) col += ',';
    const std::string& cell = m.rows[order[k]][c];
    double v = 0;
    if (blank(cell))
      col += "null";
    else if (parse_number(cell, &v))
      append_number(col, v);
    else
      return false;
  }
  s += col;
  s += ']';
  return true;
}

// Column c dictionary-coded: {"values": [distinct cells], "codes": [index per row]}.
void text_column(const CsvCells& m, std::size_t c, const std::vector<std::size_t>& order,
                 std::string& s) {
  std::map<std::string, int> index;
  ojson values = ojson::array();
  std::string codes;
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::string& cell = m.rows[order[k]][c];
    auto [it, fresh] = index.try_emplace(cell, static_cast<int>(index.size()));
    if (fresh) values.push_back(cell);
    if (k) codes += ',';
    codes += std::to_string(it->second);
  }
  s += R"({"values":)";
  s += ascii_dump(values);
  s += R"(,"codes":[)";
  s += codes;
  s += "]}";
}

// The member index of every row (an error names the line), and the rows sorted by it.
std::optional<std::string> member_order(const CsvCells& m, const std::string& source,
                                        std::vector<std::size_t>* order) {
  std::vector<double> member(m.rows.size());
  for (std::size_t r = 0; r < m.rows.size(); ++r) {
    double v = -1;
    if (!parse_number(m.rows[r][0], &v) || v < 0 || v != std::floor(v) || v > 9e15)
      return fmt::format("{}:{}: column 'member': '{}' is not a member index (a non-negative "
                         "integer); members.csv must be the one written by cotrans sweep",
                         source, m.lines[r], m.rows[r][0]);
    member[r] = v;
  }
  order->resize(m.rows.size());
  std::iota(order->begin(), order->end(), std::size_t{0});
  std::stable_sort(order->begin(), order->end(),
                   [&](std::size_t a, std::size_t b) { return member[a] < member[b]; });
  return std::nullopt;
}

// summary.json parsed and checked for its schema; an error names the file and the fix.
std::optional<std::string> parse_summary(const std::string& text, const std::string& source,
                                         ojson* out) {
  try {
    *out = ojson::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    return fmt::format("{}: not valid JSON (byte {}): {}; rerun the sweep (cotrans sweep "
                       "--resume) to rewrite it",
                       source, e.byte, e.what());
  }
  if (!out->is_object())
    return fmt::format("{}: expected a JSON object with \"schema\": \"{}\"", source, kSchema);
  const auto it = out->find("schema");
  if (it == out->end() || !it->is_string() || it->get<std::string>() != kSchema)
    return fmt::format("{}: key 'schema' is {}, expected \"{}\" (the summary of a cotrans sweep; "
                       "the summary of one run is shown by report.html instead)",
                       source, it == out->end() ? "missing" : it->dump(), kSchema);
  return std::nullopt;
}

// Position in a CSV text.
struct CsvCursor {
  std::string_view text;
  std::size_t at = 0;
  int line = 1;
  bool eof() const { return at >= text.size(); }
};

// Reads one row of fields; false when the text ended inside a quoted field.
bool read_row(CsvCursor& cur, std::vector<std::string>& row) {
  row.clear();
  std::string field;
  bool quoted = false, was_quoted = false;
  while (!cur.eof()) {
    const char ch = cur.text[cur.at++];
    if (quoted) {
      if (ch == '"' && cur.at < cur.text.size() && cur.text[cur.at] == '"') {
        field += '"';
        ++cur.at;
      } else if (ch == '"') {
        quoted = false;
      } else {
        if (ch == '\n') ++cur.line;
        field += ch;
      }
    } else if (ch == '"' && field.empty() && !was_quoted) {
      quoted = was_quoted = true;
    } else if (ch == ',') {
      row.push_back(std::move(field));
      field.clear();
      was_quoted = false;
    } else if (ch == '\n') {
      ++cur.line;
      break;
    } else if (ch != '\r') {
      field += ch;
    }
  }
  row.push_back(std::move(field));
  return !quoted;
}

}  // namespace

std::optional<std::string> parse_csv_cells(std::string_view text, const std::string& source,
                                           CsvCells& out) {
  out = CsvCells{};
  CsvCursor cur{text};
  if (cur.eof() || !read_row(cur, out.header) || (out.header.size() == 1 && out.header[0].empty()))
    return fmt::format("{}:1: no header line; members.csv starts with the line "
                       "\"member,held,verdict,...\" written by cotrans sweep",
                       source);
  std::vector<std::string> row;
  while (!cur.eof()) {
    const int line = cur.line;
    const bool closed = read_row(cur, row);
    const bool last = cur.eof();
    const bool ended = last && !text.empty() && text.back() == '\n';
    if (row.size() == 1 && blank(row[0])) continue;  // blank line
    if (!closed || row.size() != out.header.size()) {
      if (last && !ended) {  // killed while writing its last row
        out.partial_last_line = true;
        break;
      }
      return closed ? fmt::format("{}:{}: {} fields, the header has {}; every row of members.csv "
                                  "has one field per header column",
                                  source, line, row.size(), out.header.size())
                    : fmt::format("{}:{}: a quoted field is not closed", source, line);
    }
    out.rows.push_back(row);
    out.lines.push_back(line);
  }
  return std::nullopt;
}

std::optional<std::string> sweep_data_json(const std::string& summary_json, const CsvCells& members,
                                           const std::string& members_source, std::string* out) {
  ojson summary;
  if (auto err = parse_summary(summary_json, "summary.json", &summary)) return err;
  for (const char* want : {"member", "held", "verdict"}) {
    if (std::find(members.header.begin(), members.header.end(), want) == members.header.end())
      return fmt::format("{}:1: no column '{}'; members.csv starts with the columns "
                         "member,held,verdict (written by cotrans sweep)",
                         members_source, want);
  }
  if (members.header[0] != "member")
    return fmt::format("{}:1: the first column is '{}', expected 'member'", members_source,
                       members.header[0]);
  std::vector<std::size_t> order;
  if (auto err = member_order(members, members_source, &order)) return err;

  std::string s;
  s.reserve(256 + summary_json.size() + members.rows.size() * members.header.size() * 9);
  fmt::format_to(std::back_inserter(s),
                 R"({{"format":"cotrans-sweep-data","version":1,"generator":{},"summary":)",
                 ascii_dump(fmt::format("cotrans {}", kVersion)));
  s += ascii_dump(summary);
  fmt::format_to(std::back_inserter(s), R"(,"members":{{"rows":{},"columns":)", order.size());
  s += ascii_dump(ojson(members.header));
  std::string text;
  s += R"(,"numeric":{)";
  bool first = true;
  for (std::size_t c = 0; c < members.header.size(); ++c) {
    std::string col = (first ? "" : ",") + ascii_dump(ojson(members.header[c])) + ":";
    if (numeric_column(members, c, order, col)) {
      s += col;
      first = false;
    } else {
      text += (text.empty() ? "" : ",") + ascii_dump(ojson(members.header[c])) + ":";
      text_column(members, c, order, text);
    }
  }
  s += R"(},"text":{)";
  s += text;
  fmt::format_to(std::back_inserter(s), R"(}},"partial_last_line":{}}}}})",
                 members.partial_last_line);
  *out = script_safe(s);
  return std::nullopt;
}

std::vector<std::string> sweep_template_candidates() {
#ifdef COTRANS_SWEEP_TEMPLATE_BUILD
  const char* build = COTRANS_SWEEP_TEMPLATE_BUILD;
#else
  const char* build = nullptr;
#endif
  return template_candidates(kTemplateName, "COTRANS_SWEEP_TEMPLATE", build);
}

std::optional<std::string> write_sweep_report(const fs::path& dir) {
  std::error_code ec;
  for (const auto& c : sweep_template_candidates())
    if (fs::is_regular_file(c, ec)) return write_sweep_report(dir, c);
  std::string where;
  for (const auto& c : sweep_template_candidates()) where += fmt::format("\n  {}", c);
  return fmt::format("sweep.html not written: the page template ({}) was not found; it is built "
                     "by CMake when node and npm are installed (scripts/install-deps.sh). "
                     "Looked in:{}",
                     kTemplateName, where);
}

std::optional<std::string> write_sweep_report(const fs::path& dir, const fs::path& template_path) {
  const auto fail = [](const std::string& why) { return "sweep.html not written: " + why; };
  const auto tpl = read_whole_file(template_path.string());
  if (!tpl) return fail(fmt::format("cannot read the page template {}", template_path.string()));
  const std::size_t at = tpl->find(kMarker);
  if (at == std::string::npos || tpl->find(kMarker, at + 1) != std::string::npos)
    return fail(fmt::format("{} does not hold exactly one {} marker", template_path.string(),
                            kMarker));

  const fs::path summary_path = dir / "summary.json", members_path = dir / "members.csv";
  const auto summary = read_whole_file(summary_path.string());
  if (!summary)
    return fail(fmt::format("{}: cannot be read (is {} the --out folder of a cotrans sweep?)",
                            summary_path.string(), dir.string()));
  const auto members_text = read_whole_file(members_path.string());
  if (!members_text)
    return fail(fmt::format("{}: cannot be read (is {} the --out folder of a cotrans sweep?)",
                            members_path.string(), dir.string()));
  CsvCells members;
  if (auto err = parse_csv_cells(*members_text, members_path.string(), members)) return fail(*err);
  std::string data;
  if (auto err = sweep_data_json(*summary, members, members_path.string(), &data)) {
    // parse_summary names the file by its short name; give the full path.
    if (err->rfind("summary.json:", 0) == 0) err = summary_path.string() + err->substr(12);
    return fail(*err);
  }

  std::string html;
  html.reserve(tpl->size() + data.size());
  html.append(*tpl, 0, at).append(data).append(*tpl, at + std::string_view(kMarker).size());
  std::string err;
  if (!write_file_atomic((dir / "sweep.html").string(), html, &err)) return fail(err);
  return std::nullopt;
}

}  // namespace cotrans::io
