// cotrans._cotrans: scenarios (load, build from a tree, the team generator) and `run`.
//
// Errors cross into Python as plain values (a dict naming file, line, column, key, message
// and fix), which the pure-Python layer raises as cotrans.ScenarioError: the messages are
// those of the command-line tool, built by the same loader and checks.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "bindings.h"
#include "cotrans/feasibility.h"
#include "cotrans/formation.h"
#include "cotrans/simulate.h"
#include "io/csv.h"
#include "io/run_folder.h"
#include "io/scenario_json.h"
#include "io/scenario_yaml.h"
#include "io/summary_json.h"

namespace py = pybind11;

namespace cotrans::python {
namespace {

}  // namespace

py::dict load_error_dict(const io::LoadError& e) {
  py::dict d;
  d["file"] = e.file;
  d["line"] = e.line;
  d["column"] = e.column;
  d["key"] = e.key;
  d["message"] = e.message;
  d["fix"] = e.fix;
  d["text"] = e.to_string();
  return d;
}

namespace {

/// (Scenario, None) or (None, error dict).
py::tuple load_result(const std::optional<io::LoadError>& err, Scenario&& sc) {
  if (err) return py::make_tuple(py::none(), load_error_dict(*err));
  return py::make_tuple(py::cast(std::move(sc)), py::none());
}

py::tuple load_file(const std::string& path) {
  Scenario sc;
  auto err = io::load_scenario_file(path, sc);
  return load_result(err, std::move(sc));
}

py::tuple load_string(const std::string& yaml, const std::string& source_name) {
  Scenario sc;
  auto err = io::load_scenario_string(yaml, source_name, sc);
  return load_result(err, std::move(sc));
}

py::tuple load_builtin(const std::string& name) {
  const char* text = builtin_scenario_text(name);
  if (!text) {
    io::LoadError e;
    e.file = name;
    e.message = "no built-in scenario named '" + name + "'";
    e.fix = "one of: " + builtin_scenario_list();
    return py::make_tuple(py::none(), load_error_dict(e));
  }
  Scenario sc;
  auto err = io::load_scenario_string(text, name + ".yaml", sc);
  sc.source = "(built in) scenarios/" + name + ".yaml";
  return load_result(err, std::move(sc));
}

/// `cotrans init N [--shape S] [--spread X]`: the generated scenario, or (None, message).
py::tuple init_team(int num_uavs, const std::string& shape, std::optional<double> spread) {
  TeamSpec spec;
  spec.num_uavs = num_uavs;
  if (shape == "prism") spec.shape = TeamSpec::Shape::kPrism;
  if (spread) spec.formation.spread = *spread;
  scale_payload_to_team(spec);  // N > 8: a larger prism payload, as `cotrans init` does
  std::string error;
  std::optional<Scenario> s = generate_scenario(spec, &error);
  if (!s) return py::make_tuple(py::none(), error);
  return py::make_tuple(py::cast(std::move(*s)), py::none());
}

std::optional<std::string> run_preflight(const Scenario& sc) {
  py::gil_scoped_release release;
  return preflight(sc);
}

// check_feasibility as a dict: {feasible, reason, checks: [{name, ok, margin, detail}]}.
py::dict run_feasibility(const Scenario& sc) {
  Feasibility f;
  {
    py::gil_scoped_release release;
    f = check_feasibility(sc);
  }
  py::list checks;
  for (const FeasibilityCheck& c : f.checks) {
    py::dict d;
    d["name"] = c.name;
    d["ok"] = c.ok;
    d["margin"] = c.margin;
    d["detail"] = c.detail;
    checks.append(d);
  }
  py::dict out;
  out["feasible"] = f.feasible;
  out["reason"] = f.reason() ? py::cast(*f.reason()) : py::none();
  out["checks"] = checks;
  return out;
}

void bind_scenario_class(py::module_& m) {
  py::class_<Scenario>(m, "ScenarioData")
      .def_readonly("name", &Scenario::name)
      .def_readonly("source", &Scenario::source)
      .def_readonly("warnings", &Scenario::warnings)
      .def_readonly("duration", &Scenario::duration)
      .def_property_readonly("num_uavs", [](const Scenario& s) { return s.model.num_uavs(); })
      .def("to_json", [](const Scenario& s) { return io::scenario_to_json(s).dump(); })
      .def("provenance_json",
           [](const Scenario& s) { return io::scenario_provenance_json(s).dump(); })
      .def(py::pickle(
          [](const Scenario& s) {
            return py::make_tuple(io::scenario_to_json(s).dump(), s.name, s.source);
          },
          [](const py::tuple& t) {
            Scenario sc;
            const auto name = t[1].cast<std::string>();
            if (auto err = io::load_scenario_string(t[0].cast<std::string>(), name, sc))
              throw std::runtime_error(err->to_string());
            sc.name = name;
            sc.source = t[2].cast<std::string>();
            return sc;
          }));
}

}  // namespace

void bind_scenarios(py::module_& m) {
  bind_scenario_class(m);
  m.def("load_file", &load_file, py::arg("path"));
  m.def("load_string", &load_string, py::arg("yaml"), py::arg("source_name"));
  m.def("load_builtin", &load_builtin, py::arg("name"));
  m.def("builtin_names", [] { return builtin_scenario_list(); });
  m.def("init_team", &init_team, py::arg("num_uavs"), py::arg("shape"), py::arg("spread"));
  m.def("preflight", &run_preflight, py::arg("scenario"));
  m.def("feasibility", &run_feasibility, py::arg("scenario"));
}

}  // namespace cotrans::python
