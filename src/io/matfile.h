#pragma once
// trajectory.mat: the run's log for MATLAB / Octave, MAT version 5 (zlib-compressed where
// libmatio has zlib), written with libmatio.
//
// One variable per CSV column, named as in the CSV header ("t", "xL", "de1_2", ...), each a
// num_rows x 1 double column, so `load trajectory.mat; plot(t, deL)` works as is. A name
// that is not a valid MATLAB identifier is made one (mat_variable_name) and the mapping is
// reported in *message.
#include <string>

#include "io/csv.h"

namespace cotrans::io {

/// True when cotrans was built with libmatio (COTRANS_HAVE_MATIO).
bool matfile_supported();

/// A valid MATLAB variable name for a CSV column name: letters, digits and '_', starting with
/// a letter (else prefixed "x"), at most 63 characters. Valid names are returned unchanged.
std::string mat_variable_name(const std::string& column);

/// Writes `table` to `path` (replaced atomically). Returns false with a reason in *message
/// (also when libmatio is missing); on success *message lists renamed columns, if any.
bool write_mat_file(const std::string& path, const CsvTable& table, std::string* message);

/// Reads the CSV at csv_path (e.g. DIR/trajectory.csv) and writes it to mat_path.
bool write_mat_file_from_csv(const std::string& csv_path, const std::string& mat_path,
                             std::string* message);

}  // namespace cotrans::io
