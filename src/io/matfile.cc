#include "io/matfile.h"

#include "io/signal_cleanup.h"

#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <set>
#include <vector>

#include <fmt/format.h>

#ifdef COTRANS_HAVE_MATIO
#include <dlfcn.h>
#include <matio.h>

#include <mutex>
#endif

namespace cotrans::io {

#ifdef COTRANS_HAVE_MATIO
namespace {

// libmatio, opened on first use (CMakeLists.txt says why it is not linked): the five
// functions write_mat_file calls, with the types of <matio.h>.
struct Matio {
  decltype(&Mat_CreateVer) CreateVer = nullptr;
  decltype(&Mat_VarCreate) VarCreate = nullptr;
  decltype(&Mat_VarWrite) VarWrite = nullptr;
  decltype(&Mat_VarFree) VarFree = nullptr;
  decltype(&Mat_Close) Close = nullptr;
  std::string error;  ///< why it could not be loaded (empty: loaded)
};

template <class F>
bool resolve(void* lib, const char* name, F& f, std::string& error) {
  f = reinterpret_cast<F>(::dlsym(lib, name));
  if (!f) error = fmt::format("{} has no symbol {}", COTRANS_MATIO_SONAME, name);
  return f != nullptr;
}

const Matio& matio() {
  static Matio m;
  static std::once_flag once;
  std::call_once(once, [] {
    void* lib = ::dlopen(COTRANS_MATIO_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
      const char* why = ::dlerror();
      m.error = fmt::format("cannot load {} ({}); install it (apt-get install libmatio-dev)",
                            COTRANS_MATIO_SONAME, why ? why : "not found");
      return;
    }
    // Never closed: the library stays for the life of the process. The chain stops at
    // the first missing symbol, which m.error then names.
    (void)(resolve(lib, "Mat_CreateVer", m.CreateVer, m.error) &&
           resolve(lib, "Mat_VarCreate", m.VarCreate, m.error) &&
           resolve(lib, "Mat_VarWrite", m.VarWrite, m.error) &&
           resolve(lib, "Mat_VarFree", m.VarFree, m.error) &&
           resolve(lib, "Mat_Close", m.Close, m.error));
  });
  return m;
}

}  // namespace
#endif

bool matfile_supported() {
#ifdef COTRANS_HAVE_MATIO
  return matio().error.empty();
#else
  return false;
#endif
}

std::string mat_variable_name(const std::string& column) {
  std::string s;
  for (unsigned char c : column) s += (std::isalnum(c) || c == '_') ? static_cast<char>(c) : '_';
  if (s.empty() || !std::isalpha(static_cast<unsigned char>(s[0]))) s.insert(0, 1, 'x');
  if (s.size() > 63) s.resize(63);  // MATLAB's namelengthmax
  return s;
}

bool write_mat_file(const std::string& path, const CsvTable& table, std::string* message) {
  std::string note;
#ifndef COTRANS_HAVE_MATIO
  (void)path;
  (void)table;
  if (message)
    *message =
        "trajectory.mat not written: cotrans was built without libmatio "
        "(apt-get install libmatio-dev, then rebuild)";
  return false;
#else
  const Matio& lib = matio();
  if (!lib.error.empty()) {
    if (message) *message = "trajectory.mat not written: " + lib.error;
    return false;
  }
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path temp =
      target.parent_path() / fmt::format(".{}.tmp-{}", target.filename().string(), ::getpid());
  const RemoveOnSignal on_signal(temp.string());
  auto fail = [&](const std::string& why) {
    std::error_code ec;
    fs::remove(temp, ec);
    if (message) *message = fmt::format("writing {}: {}", path, why);
    return false;
  };

  mat_t* mat = lib.CreateVer(temp.c_str(), nullptr, MAT_FT_MAT5);
  if (!mat) return fail("cannot create the file");

  const std::size_t rows = static_cast<std::size_t>(table.num_rows());
  const std::size_t cols = static_cast<std::size_t>(table.num_columns());
  std::vector<double> column(rows);
  std::set<std::string> used;
  for (std::size_t c = 0; c < cols; ++c) {
    // One variable per column, named as in the CSV; unique after sanitising.
    std::string name = mat_variable_name(table.columns[c]);
    for (int k = 2; used.count(name); ++k)
      name = mat_variable_name(fmt::format("{}_{}", table.columns[c], k));
    used.insert(name);
    if (name != table.columns[c])
      note += fmt::format("{}{} -> {}", note.empty() ? "" : ", ", table.columns[c], name);

    for (std::size_t r = 0; r < rows; ++r) column[r] = table.values[r * cols + c];
    std::size_t dims[2] = {rows, 1};
    matvar_t* var = lib.VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, column.data(),
                                  MAT_F_DONT_COPY_DATA);
    if (!var) {
      lib.Close(mat);
      return fail(fmt::format("cannot create variable {}", name));
    }
    int rc = lib.VarWrite(mat, var, MAT_COMPRESSION_ZLIB);
    if (rc != 0) rc = lib.VarWrite(mat, var, MAT_COMPRESSION_NONE);  // matio without zlib
    lib.VarFree(var);
    if (rc != 0) {
      lib.Close(mat);
      return fail(fmt::format("cannot write variable {}", name));
    }
  }
  if (lib.Close(mat) != 0) return fail("cannot close the file");
  std::error_code ec;
  fs::rename(temp, target, ec);
  if (ec) return fail(ec.message());
  if (message)
    *message = note.empty() ? std::string() : fmt::format("renamed for MATLAB: {}", note);
  return true;
#endif
}

bool write_mat_file_from_csv(const std::string& csv_path, const std::string& mat_path,
                             std::string* message) {
  CsvTable table;
  if (auto err =
          read_csv(csv_path, table, /*allow_non_finite=*/true)) {  // NaN is a valid MAT value
    if (message) *message = err->to_string();
    return false;
  }
  return write_mat_file(mat_path, table, message);
}

}  // namespace cotrans::io
