#pragma once
// The parts of the cotrans._cotrans extension module, one function per area.
#include <pybind11/pybind11.h>

#include <string>

#include "io/scenario_yaml.h"

namespace cotrans::python {

void bind_scenarios(pybind11::module_& m);  // scenario_bindings.cc
void bind_run(pybind11::module_& m);        // run_bindings.cc
void bind_sweep(pybind11::module_& m);      // sweep_bindings.cc (with the sweep engine)
void bind_loop(pybind11::module_& m);       // loop_bindings.cc (Plant, Controller, References)

/// A loader error as {file, line, column, key, message, fix, text} (cotrans.ScenarioError).
pybind11::dict load_error_dict(const io::LoadError& e);

/// The text of a scenario shipped in scenarios/ (embedded at build time), or null.
const char* builtin_scenario_text(const std::string& name);
/// Their names, comma-separated.
std::string builtin_scenario_list();

}  // namespace cotrans::python
