// cotrans._cotrans: the C++ library seen from Python. The public face is the pure-Python
// package `cotrans` (python/cotrans/), which wraps these functions; see docs/python.md.
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "cotrans/version.h"

PYBIND11_MODULE(_cotrans, m) {
  m.doc() = "cotrans C++ core (use the `cotrans` package)";
  m.attr("version") = cotrans::kVersion;
  m.attr("git_commit") = cotrans::kGitCommit;
  cotrans::python::bind_scenarios(m);
  cotrans::python::bind_run(m);
  cotrans::python::bind_loop(m);
  cotrans::python::bind_sweep(m);
}
