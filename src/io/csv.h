#pragma once
// Numeric CSV files: a header line of column names, then rows of numbers.
//
// Reading: columns are looked up by name; blank lines and lines starting with '#' are
// skipped; fields may carry surrounding spaces; every field must be a number (finite unless
// allowed otherwise). Every error names the file, the line and the column.
// Writing: CsvWriter writes through an AtomicFile (nothing appears at the target until
// commit()), numbers in the shortest form that reads back to the same double.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "io/atomic_file.h"

namespace cotrans::io {

struct CsvTable {
  std::string source;                ///< file name, for messages
  std::vector<std::string> columns;  ///< header names, in file order
  std::vector<double> values;        ///< row-major, num_rows() x num_columns()
  std::vector<int> lines;            ///< 1-based file line of each row
  int header_line = 0;               ///< 1-based file line of the header

  int num_rows() const { return static_cast<int>(lines.size()); }
  int num_columns() const { return static_cast<int>(columns.size()); }
  /// Index of a column, or -1.
  int find(std::string_view name) const;
  double at(int row, int col) const { return values[static_cast<std::size_t>(row) * columns.size() + col]; }
};

struct CsvError {
  std::string file;
  int line = 0;         ///< 1-based, 0 if not about one line
  std::string column;   ///< column name (or "field k" when the header has none), may be empty
  std::string message;
  std::string fix;      ///< what to do (may be empty)
  /// "FILE:LINE: error: column 'C': MESSAGE\n  fix: FIX" (the fix line only when there is one).
  std::string to_string() const;
};

/// Parses CSV text. Non-finite fields ("nan", "inf") are errors unless allow_non_finite
/// (e.g. for reading back a trajectory that logs NaN for "not available").
std::optional<CsvError> parse_csv(std::string_view text, const std::string& source, CsvTable& out,
                                  bool allow_non_finite = false);
std::optional<CsvError> read_csv(const std::string& path, CsvTable& out,
                                 bool allow_non_finite = false);

/// Streams rows of numbers to a CSV file, atomically.
class CsvWriter {
 public:
  CsvWriter(const std::string& path, std::vector<std::string> columns);
  bool ok() const { return file_.ok(); }
  const std::string& error() const { return file_.error(); }
  const std::vector<std::string>& columns() const { return columns_; }

  /// Appends one row of columns().size() numbers.
  void row(const double* values);
  void row(const std::vector<double>& values) { row(values.data()); }
  /// Writes what is buffered and renames the file into place.
  bool commit();
  long rows_written() const { return rows_; }

 private:
  void flush_if_full();
  AtomicFile file_;
  std::vector<std::string> columns_;
  fmt::memory_buffer buf_;
  long rows_ = 0;
};

}  // namespace cotrans::io
