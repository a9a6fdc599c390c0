// cotrans._cotrans: the sweep engine (src/io/sweep_file.h, src/io/sweep_members.h) for the
// Python driver (python/cotrans/_sweep.py), which runs chunks of members on threads of this
// process or on Dask workers and merges their rows into members.csv and summary.json.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "bindings.h"
#include "io/sweep_file.h"
#include "io/sweep_folder.h"
#include "io/sweep_members.h"
#include "io/sweep_report.h"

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

/// Members `members` of the plan on `threads` threads of the sweep engine's pool
/// (io::run_members): [(member, verdict, csv line)], in member order. The GIL is released
/// while they fly.
std::vector<std::tuple<long, std::string, std::string>> run_chunk(const io::SweepPlan& plan,
                                                                  std::vector<long> members,
                                                                  int threads) {
  std::map<long, std::tuple<long, std::string, std::string>> rows;  // on_row: one call at a time
  {
    py::gil_scoped_release release;
    io::run_members(plan, members, threads, [&](const io::MemberRow& row) {
      rows[row.member] = {row.member, sweep::verdict_name(row.verdict), io::format_member_row(plan, row)};
    });
  }
  std::vector<std::tuple<long, std::string, std::string>> out;
  out.reserve(rows.size());
  for (auto& [k, r] : rows) out.push_back(std::move(r));
  return out;
}

/// The output folder (io::prepare_sweep_folder, the CLI's rules): (bytes of members.csv to
/// keep, members done), or raises ValueError with the reason in the Python spelling.
py::tuple prepare_folder(const io::SweepPlan& plan, const std::string& dir, bool resume, bool force) {
  const auto mode = resume ? io::FolderMode::kResume : force ? io::FolderMode::kReplace : io::FolderMode::kFresh;
  io::SweepFolder folder;
  if (auto err = io::prepare_sweep_folder(plan, dir, mode, &folder, {"resume=True", "force=True", "out="}))
    throw py::value_error(*err);
  return py::make_tuple(folder.keep_bytes, std::vector<long>(folder.done.begin(), folder.done.end()));
}

/// summary.json of `dir` from its members.csv (io::write_sweep_summary): its text, or raises
/// ValueError.
std::string write_summary(const io::SweepPlan& plan, const std::string& dir, const std::string& command,
                          double wall_time, long members_run, int jobs, bool complete) {
  nlohmann::ordered_json s;
  if (auto err = io::write_sweep_summary(plan, dir, {command, dir, wall_time, members_run, jobs, complete}, &s))
    throw py::value_error(*err);
  return s.dump(2) + "\n";
}

/// members.csv for appending (io::MembersFile); raises ValueError when it cannot be opened.
void bind_members_file(py::module_& m) {
  py::class_<io::MembersFile>(m, "MembersFile")
      .def(py::init([](const std::string& path, std::size_t keep_bytes, const std::string& header) {
             auto f = std::make_unique<io::MembersFile>();
             std::string err;
             if (!f->open(path, keep_bytes, header, &err)) throw py::value_error(err);
             return f;
           }),
           py::arg("path"), py::arg("keep_bytes"), py::arg("header"))
      .def("write", [](io::MembersFile& f, const std::vector<std::string>& lines) {
        for (const auto& l : lines)
          if (!f.write(l)) throw std::runtime_error("writing members.csv failed (disk full?)");
      }, py::arg("lines"))
      .def("sync", &io::MembersFile::sync)
      .def("close", &io::MembersFile::close);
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
      .def("prepare_folder", &prepare_folder, py::arg("dir"), py::arg("resume"), py::arg("force"))
      .def("write_summary", &write_summary, py::arg("dir"), py::arg("command"), py::arg("wall_time"),
           py::arg("members_run"), py::arg("jobs"), py::arg("complete"));
  bind_members_file(m);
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
    py::gil_scoped_release release;
    return io::write_sweep_report(dir);
  }, py::arg("dir"));
  m.attr("have_sweep") = true;
}

}  // namespace cotrans::python
