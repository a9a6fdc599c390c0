#include "io/csv.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include <fmt/compile.h>

#include "text.h"

namespace cotrans::io {

using cotrans::clip_echo;

int CsvTable::find(std::string_view name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

std::string CsvError::to_string() const {
  std::string s = file;
  if (line > 0) s += fmt::format(":{}", line);
  s += ": error: ";
  if (!column.empty()) s += fmt::format("column '{}': ", column);
  s += message;
  if (!fix.empty()) s += "\n  fix: " + fix;
  return s;
}

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// Splits a line at commas into trimmed fields (no quoting: the files are numeric).
void split(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(trim(line.substr(start)));
      return;
    }
    fields.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

}  // namespace

std::optional<CsvError> parse_csv(std::string_view text, const std::string& source, CsvTable& out,
                                  bool allow_non_finite) {
  out = CsvTable{};
  out.source = source;
  // A UTF-8 byte order mark (spreadsheet exports) is not part of the first column's name.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  // Lines end at LF (CRLF is accepted); a CR alone would fold the file into one line.
  if (const std::size_t cr = text.find('\r'); cr != std::string_view::npos) {
    for (std::size_t k = cr; k != std::string_view::npos; k = text.find('\r', k + 1))
      if (k + 1 == text.size() || text[k + 1] != '\n') {
        const long line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(k), '\n');
        return CsvError{source, static_cast<int>(line), "",
                        "ends its line with a carriage return alone (old Mac line endings)",
                        "save the file with LF (Unix) or CRLF (Windows) line endings, e.g. "
                        "tr '\\r' '\\n' < IN.csv > OUT.csv"};
      }
  }
  std::vector<std::string_view> fields;
  bool have_header = false;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = trim(text.substr(pos, end - pos));
    pos = end + 1;
    ++line_no;
    if (line.empty() || line.front() == '#') continue;
    split(line, fields);
    if (!have_header) {
      std::set<std::string_view> seen;
      for (std::size_t k = 0; k < fields.size(); ++k) {
        if (fields[k].empty())
          return CsvError{source, line_no, fmt::format("field {}", k + 1),
                          "the header has an empty column name", "name every column"};
        if (!seen.insert(fields[k]).second)
          return CsvError{source, line_no, clip_echo(fields[k]), "is named twice in the header",
                          "give each column its own name"};
        out.columns.emplace_back(fields[k]);
      }
      have_header = true;
      out.header_line = line_no;
      continue;
    }
    if (fields.size() != out.columns.size())
      return CsvError{source, line_no, "",
                      fmt::format("has {} fields but the header has {} columns", fields.size(),
                                  out.columns.size()),
                      "give one value per header column on every row"};
    for (std::size_t k = 0; k < fields.size(); ++k) {
      const std::string_view f = fields[k];
      double v = 0.0;
      const char* first = f.data();
      const char* last = f.data() + f.size();
      if (!f.empty() && *first == '+') ++first;
      const auto r = std::from_chars(first, last, v);
      if (f.empty() || r.ec != std::errc() || r.ptr != last)
        return CsvError{source, line_no, clip_echo(out.columns[k]),
                        fmt::format("'{}' is not a number", clip_echo(f)),
                        "write plain decimal numbers such as 2.5 or 1e-3"};
      if (!allow_non_finite && !std::isfinite(v))
        return CsvError{source, line_no, clip_echo(out.columns[k]),
                        fmt::format("'{}' is not finite", clip_echo(f)), "write finite numbers"};
      out.values.push_back(v);
    }
    out.lines.push_back(line_no);
  }
  if (!have_header)
    return CsvError{source, 0, "", "is empty (no header line)",
                    "start the file with a header line naming the columns"};
  return std::nullopt;
}

std::optional<CsvError> read_csv(const std::string& path, CsvTable& out, bool allow_non_finite) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    return CsvError{path, 0, "", "cannot be opened (no such file?)",
                    "check the path (relative paths start at the working directory)"};
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_csv(ss.str(), path, out, allow_non_finite);
}

CsvWriter::CsvWriter(const std::string& path, std::vector<std::string> columns)
    : file_(path), columns_(std::move(columns)) {
  for (std::size_t k = 0; k < columns_.size(); ++k) {
    if (k) buf_.push_back(',');
    buf_.append(columns_[k]);
  }
  buf_.push_back('\n');
}

void CsvWriter::row(const double* values) {
  // Shortest representation that reads back to the same double (fmt's Dragonbox).
  char tmp[40];
  for (std::size_t k = 0; k < columns_.size(); ++k) {
    if (k) buf_.push_back(',');
    char* end = fmt::format_to(tmp, FMT_COMPILE("{}"), values[k]);
    buf_.append(tmp, end);
  }
  buf_.push_back('\n');
  ++rows_;
  flush_if_full();
}

void CsvWriter::flush_if_full() {
  if (buf_.size() < (1u << 16)) return;
  file_.write(std::string_view(buf_.data(), buf_.size()));
  buf_.clear();
}

bool CsvWriter::commit() {
  file_.write(std::string_view(buf_.data(), buf_.size()));
  buf_.clear();
  return file_.commit();
}

}  // namespace cotrans::io
