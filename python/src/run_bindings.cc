// cotrans._cotrans: `run` (the closed loop of `cotrans run`, GIL released) and its result.
//
// The trajectory is kept column by column in C++ vectors that the numpy arrays view without
// a copy (each array's base is the result object, which owns the vectors).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bindings.h"
#include "cotrans/simulate.h"
#include "io/csv.h"
#include "io/run_folder.h"
#include "io/summary_json.h"

namespace py = pybind11;

namespace cotrans::python {
namespace {

/// Collects the trajectory column by column.
class ColumnSink final : public TrajectorySink {
 public:
  void expect(std::size_t rows) { expected_rows_ = rows; }
  void begin(const std::vector<std::string>& columns) override {
    names = columns;
    data.assign(columns.size(), {});
    for (auto& c : data) c.reserve(expected_rows_);
  }
  void row(const double* values, int count) override {
    for (int k = 0; k < count && k < static_cast<int>(data.size()); ++k) data[k].push_back(values[k]);
  }
  std::size_t rows() const { return data.empty() ? 0 : data[0].size(); }

  std::vector<std::string> names;
  std::vector<std::vector<double>> data;

 private:
  std::size_t expected_rows_ = 0;
};

struct RunResult {
  Scenario scenario;
  Summary summary;
  bool summary_only = false;
  ColumnSink log;

  std::string summary_json() const { return io::summary_to_json(summary, scenario).dump(2) + "\n"; }

  /// trajectory.csv from the columns, with the writer `cotrans run` streams through.
  bool write_csv(const std::string& path, std::string* error) const {
    io::CsvWriter w(path, log.names);
    std::vector<double> row(log.names.size());
    for (std::size_t r = 0; r < log.rows(); ++r) {
      for (std::size_t c = 0; c < row.size(); ++c) row[c] = log.data[c][r];
      w.row(row.data());
    }
    if (!w.commit()) {
      *error = "writing trajectory.csv: " + w.error();
      return false;
    }
    return true;
  }

  /// The folder `cotrans run --out DIR` writes: (ok, notes, error).
  py::tuple write(const std::string& dir, bool force, bool figures) const {
    std::string error;
    std::vector<std::string> notes;
    bool ok = false;
    {
      py::gil_scoped_release release;
      ok = write_folder(dir, force, figures, &notes, &error);
    }
    return py::make_tuple(ok, notes, error);
  }

 private:
  bool write_folder(const std::string& dir, bool force, bool figures,
                    std::vector<std::string>* notes, std::string* error) const {
    // SIGTERM/SIGHUP (and SIGINT where the host left it at its default) while writing
    // remove the temporary folder, as for `cotrans run`.
    std::optional<io::RemoveOnSignal> tmp_on_signal;
    const auto tmp = io::make_run_temp_folder(dir, force, error, &tmp_on_signal);
    if (!tmp) return false;
    io::RunFilesOptions files;
    files.summary_only = summary_only;
    files.figures = figures;
    const bool ok = (summary_only || write_csv(*tmp + "/trajectory.csv", error)) &&
                    io::write_run_files(*tmp, summary, scenario, files, notes, error) &&
                    io::move_run_folder(*tmp, dir, error);
    std::error_code ec;
    if (!ok) std::filesystem::remove_all(*tmp, ec);
    tmp_on_signal->release();
    return ok;
  }
};

std::unique_ptr<RunResult> run(const Scenario& scenario, bool summary_only) {
  auto r = std::make_unique<RunResult>();
  r->scenario = scenario;
  r->summary_only = summary_only;
  const double rows = scenario.duration * scenario.simulation.output_rate + 2.0;
  if (!summary_only && rows < 1e8) r->log.expect(static_cast<std::size_t>(rows));
  py::gil_scoped_release release;
  r->summary = simulate(r->scenario, summary_only ? nullptr : &r->log);
  return r;
}

/// Column k as a read-only numpy array viewing the result's vector (no copy).
py::array column(py::object self, std::size_t k) {
  const RunResult& r = self.cast<const RunResult&>();
  if (k >= r.log.data.size()) throw py::index_error("column index out of range");
  const std::vector<double>& v = r.log.data[k];
  py::array a(py::dtype::of<double>(), {static_cast<py::ssize_t>(v.size())},
              {static_cast<py::ssize_t>(sizeof(double))}, v.data(), self);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

}  // namespace

void bind_run(py::module_& m) {
  py::class_<RunResult>(m, "RunResult")
      .def_property_readonly("columns", [](const RunResult& r) { return r.log.names; })
      .def_property_readonly("rows", [](const RunResult& r) { return r.log.rows(); })
      .def_readonly("scenario", &RunResult::scenario)
      .def_readonly("summary_only", &RunResult::summary_only)
      .def_property_readonly("held", [](const RunResult& r) { return r.summary.constraints_held; })
      .def_property_readonly("numerical_failure",
                             [](const RunResult& r) { return r.summary.numerical_failure; })
      .def("summary_json", &RunResult::summary_json)
      .def("column", &column, py::arg("index"))
      .def("write", &RunResult::write, py::arg("dir"), py::arg("force"), py::arg("figures"));
  m.def("run", &run, py::arg("scenario"), py::arg("summary_only") = false);
}

}  // namespace cotrans::python
