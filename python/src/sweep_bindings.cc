// cotrans._cotrans: the sweep engine (src/io/sweep_file.h, src/io/sweep_members.h) for the
// Python driver (python/cotrans/_sweep.py), which runs chunks of members on threads of this
// process or on Dask workers and merges their rows into members.csv and summary.json.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <fmt/format.h>
#include <string>
#include <thread>
#include <vector>

#include "bindings.h"
#include "io/sweep_file.h"
#include "io/sweep_members.h"
#if __has_include("io/sweep_report.h")
#include "io/sweep_report.h"
#define COTRANS_PY_SWEEP_REPORT 1
#endif

namespace py = pybind11;

namespace cotrans::python {
namespace {

io::BuiltinScenarios builtins() {
  return [](const std::string& name) -> std::optional<std::string> {
    if (const char* t = builtin_scenario_text(name)) return std::string(t);
    return std::nullopt;
  };
}

py::tuple plan_result(const std::optional<io::LoadError>& err, io::SweepPlan&& plan) {
  if (err) return py::make_tuple(py::none(), load_error_dict(*err));
  return py::make_tuple(py::cast(std::move(plan)), py::none());
}

/// Members `members` of the plan on `threads` threads: [(member, verdict, csv line)], in
/// member order. The GIL is released while they fly.
std::vector<std::tuple<long, std::string, std::string>> run_chunk(const io::SweepPlan& plan,
                                                                  std::vector<long> members,
                                                                  int threads) {
  std::vector<std::tuple<long, std::string, std::string>> out(members.size());
  {
    py::gil_scoped_release release;
    std::atomic<std::size_t> next{0};
    auto work = [&] {
      for (std::size_t i; (i = next.fetch_add(1)) < members.size();) {
        const io::MemberRow row = io::run_member(plan, members[i]);
        out[i] = {members[i], sweep::verdict_name(row.verdict), io::format_member_row(plan, row)};
      }
    };
    const int n = std::clamp<int>(threads, 1, static_cast<int>(std::max<std::size_t>(members.size(), 1)));
    std::vector<std::thread> pool;
    for (int j = 1; j < n; ++j) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
  }
  return out;
}

/// summary.json of the rows in `members_csv` (text of members.csv), or raises ValueError.
std::string summary_json(const io::SweepPlan& plan, const std::string& members_csv,
                         const std::string& source, const std::string& command,
                         const std::string& out_dir, double wall_time, long members_run, int jobs,
                         bool complete) {
  io::MembersTable table;
  if (auto err = io::parse_members_csv(members_csv, source, table)) throw py::value_error(*err);
  io::SweepRunInfo info{command, out_dir, wall_time, members_run, jobs, complete};
  return io::sweep_summary(plan, table, info).dump(2) + "\n";
}

/// (complete rows' byte count, members present) of a members.csv text, for --resume.
py::tuple parse_rows(const std::string& text, const std::string& source) {
  io::MembersTable table;
  if (auto err = io::parse_members_csv(text, source, table)) throw py::value_error(*err);
  const int c = table.find("member");
  std::vector<long> members;
  for (const auto& r : table.rows) members.push_back(std::stol(r[static_cast<std::size_t>(c)]));
  return py::make_tuple(table.complete_bytes, members, table.columns);
}

}  // namespace

void bind_sweep(py::module_& m) {
  py::class_<io::SweepPlan>(m, "SweepPlan")
      .def_readonly("file", &io::SweepPlan::file)
      .def_readonly("name", &io::SweepPlan::name)
      .def_readonly("count", &io::SweepPlan::count)
      .def_readonly("seed", &io::SweepPlan::seed)
      .def_readonly("base_label", &io::SweepPlan::base_label)
      .def_readonly("base_warnings", &io::SweepPlan::base_warnings)
      .def_property_readonly("fingerprint",
                             [](const io::SweepPlan& p) { return fmt::format("{:016x}", p.fingerprint); })
      .def_property_readonly("columns", [](const io::SweepPlan& p) { return io::members_csv_columns(p); })
      .def("header", [](const io::SweepPlan& p) { return io::members_csv_header(p); })
      .def("run_chunk", &run_chunk, py::arg("members"), py::arg("threads") = 1)
      .def("summary_json", &summary_json, py::arg("members_csv"), py::arg("source"),
           py::arg("command"), py::arg("out_dir"), py::arg("wall_time"), py::arg("members_run"),
           py::arg("jobs"), py::arg("complete"));
  m.def("load_sweep_file", [](const std::string& path) {
    io::SweepPlan plan;
    auto err = io::load_sweep_file(path, builtins(), plan);
    return plan_result(err, std::move(plan));
  }, py::arg("path"));
  m.def("load_sweep_string", [](const std::string& text, const std::string& source_name,
                                const std::string& base_dir) {
    io::SweepPlan plan;
    auto err = io::load_sweep_string(text, source_name, base_dir, builtins(), plan);
    return plan_result(err, std::move(plan));
  }, py::arg("text"), py::arg("source_name"), py::arg("base_dir"));
  m.def("parse_members_csv", &parse_rows, py::arg("text"), py::arg("source"));
  m.def("write_sweep_report", [](const std::string& dir) -> std::optional<std::string> {
#ifdef COTRANS_PY_SWEEP_REPORT
    py::gil_scoped_release release;
    return io::write_sweep_report(dir);
#else
    (void)dir;
    return "this cotrans was built without the sweep report";
#endif
  }, py::arg("dir"));
  m.attr("have_sweep") = true;
}

}  // namespace cotrans::python
