// cotrans._cotrans: the parts of the closed loop for a loop of the caller's own (a robot, an
// other simulator, a notebook): Plant, Controller (the model/data controller of
// cotrans/control/controller_model.h), References (the generator and its formation filter
// clock), Measurement and ReferenceSample. docs/python.md, "Your own loop", shows the loop;
// flown as simulate()'s zero-order hold flies it, it gives `run`'s trajectory bit for bit.
//
// Measurement and ReferenceSample fields are numpy views of the C++ objects (writable for a
// measurement, so another simulator's state can be written into one; read-only for a
// reference sample); commands and states come back as copies.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "bindings.h"
#include "cotrans/control/controller_model.h"
#include "cotrans/control/simulator_bridge.h"
#include "cotrans/filter_clock.h"
#include "cotrans/integrate.h"
#include "cotrans/plant.h"
#include "cotrans/reference.h"
#include "cotrans/scenario.h"

namespace py = pybind11;

namespace cotrans::python {
namespace {

/// A column-major (Eigen's layout) view of `rows x cols` doubles owned by `owner`; a vector
/// when cols is 0.
py::array view(double* data, py::ssize_t rows, py::ssize_t cols, py::handle owner, bool writable) {
  const auto d = static_cast<py::ssize_t>(sizeof(double));
  py::array a = cols == 0 ? py::array(py::dtype::of<double>(), {rows}, {d}, data, owner)
                          : py::array(py::dtype::of<double>(), {rows, cols}, {d, d * rows}, data, owner);
  if (!writable) a.attr("setflags")(py::arg("write") = false);
  return a;
}

template <class M>
py::array view(M& m, py::handle owner, bool writable) {
  return view(m.data(), m.rows(), M::ColsAtCompileTime == 1 ? 0 : m.cols(), owner, writable);
}

/// Copies `value` (shape (rows,) when cols is 0, else (rows, cols)) into `out`, or raises
/// ValueError naming `what` and the shape expected.
void assign(const char* what, py::handle value, double* out, py::ssize_t rows, py::ssize_t cols) {
  const auto a = py::array_t<double, py::array::f_style | py::array::forcecast>::ensure(value);
  const bool vector = cols == 0;
  const bool fits = a && a.ndim() == (vector ? 1 : 2) && a.shape(0) == rows &&
                    (vector || a.shape(1) == cols);
  if (!fits)
    throw py::value_error(vector ? fmt::format("{}: expected an array of shape ({},)", what, rows)
                                 : fmt::format("{}: expected an array of shape ({}, {})", what,
                                               rows, cols));
  std::copy(a.data(), a.data() + rows * (vector ? 1 : cols), out);
}

template <class M>
void assign(const char* what, py::handle value, M& out) {
  assign(what, value, out.data(), out.rows(), M::ColsAtCompileTime == 1 ? 0 : out.cols());
}

/// Raises the Python exception for a failed Status: ValueError for what the caller passed
/// (sizes, arguments, call order), RuntimeError for what happened in the law.
[[noreturn]] void raise(const Status& st) {
  switch (st.code) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kSizeMismatch:
    case StatusCode::kFailedPrecondition:
      throw py::value_error(st.to_string());
    default:
      throw std::runtime_error(st.to_string());
  }
}

/// The plant of a scenario (eqs. (1)-(2), the hybrid cables) on the scenario's integrator.
class Plant {
 public:
  explicit Plant(const Scenario& s)
      : model_(s.model), integrator_(model_, s.integrator), ws_(model_),
        state_(make_initial_state(model_, s.initial)), input_(model_.num_uavs()) {
    resolve_cable_impulses(model_, state_, ws_);  // consistent initial velocities, as run
  }
  int num_uavs() const { return model_.num_uavs(); }
  double t() const { return state_.t; }
  Eigen::VectorXd state() const { return state_.x; }
  std::vector<bool> taut() const { return {state_.taut.begin(), state_.taut.end()}; }

  Measurement measure() const {
    Measurement m(num_uavs());
    cotrans::measure(model_, state_, m);
    return m;
  }

  /// Holds thrusts F (N) and torques tau (3 x N) (and the wind at the payload and each
  /// vehicle, 3 x (N + 1), when given) from the plant's time to t_end.
  void advance(py::handle F, py::handle tau, double t_end, py::handle wind) {
    assign("F", F, input_.thrust);
    assign("tau", tau, input_.torque);
    if (!wind.is_none()) assign("wind", wind, input_.wind);
    integrator_.evaluate(state_, input_);  // as simulate() does before each period
    if (!integrator_.advance(state_, input_, t_end)) throw std::runtime_error(integrator_.error());
  }

  /// Cable tensions T_i [N] at the current state under the last input held.
  Eigen::VectorXd tensions() { return integrator_.evaluate(state_, input_).tension; }

 private:
  Model model_;  // before the integrator, which keeps a reference to it
  Integrator integrator_;
  PlantWorkspace ws_;
  State state_;
  PlantInput input_;
};

/// The scenario's controller as model + data, told what the scenario's team knows
/// (controller.known; default: the plant's own values).
class PyController {
 public:
  explicit PyController(const Scenario& s) : controller_(make(s)), data_(*controller_) {}

  void reset(const Measurement& meas0) {
    if (Status st = data_.reset(*controller_, meas0); !st.ok()) raise(st);
  }
  /// One control period: the commands for [t, t + Tc), the estimates advanced to t + Tc.
  py::tuple step(double t, const Measurement& meas, const ReferenceSample& ref) {
    if (Status st = controller_step(*controller_, data_, t, meas, ref); !st.ok()) raise(st);
    return py::make_tuple(Eigen::VectorXd(data_.output.F), Eigen::Matrix3Xd(data_.output.tau));
  }
  const Controller& controller() const { return *controller_; }
  const ControllerData& data() const { return data_; }
  /// C14: the load the balanced formation leans into at t, from the current estimates.
  FormationLoad formation_load(double t) const { return cotrans::formation_load(*controller_, data_, t); }

 private:
  static Controller make(const Scenario& s) {
    Status st;
    auto c = Controller::create(s.controller, known_parameters(s.model, s.known),
                                s.simulation.control_rate, &st);
    if (!c) raise(st);
    return std::move(*c);
  }
  std::optional<Controller> controller_;  // before data_, which is sized from it
  ControllerData data_;
};

/// The scenario's references and the clock of its formation filter.
class References {
 public:
  explicit References(const Scenario& s) : gen_(make(s)), clock_(*gen_) {
    if (!clock_.start(0.0, &fault_)) throw std::runtime_error(gen_->describe(fault_));
  }
  ReferenceSample sample(double t, const std::optional<FormationLoad>& load) {
    ReferenceSample r = gen_->make_sample();
    if (!gen_->sample(t, r, &fault_, clock_.state_at(t), load ? &*load : nullptr))
      throw std::runtime_error(gen_->describe(fault_));
    return r;
  }
  /// The scenario's references with p_dL replaced by the waypoint spline through (t_j, p_j)
  /// (reference_path.h); p holds one row per time.
  /// `scenario`: a cotrans.Scenario (its ScenarioData) or the ScenarioData itself.
  static std::unique_ptr<References> from_waypoints(const py::object& scenario,
                                                    const std::vector<double>& t,
                                                    const Eigen::MatrixXd& p) {
    Scenario s = py::hasattr(scenario, "_data") ? scenario.attr("_data").cast<Scenario>()
                                                : scenario.cast<Scenario>();
    if (p.cols() != 3) throw py::value_error("p: expected an array of shape (n, 3)");
    std::vector<Vec3> points;
    for (Eigen::Index j = 0; j < p.rows(); ++j) points.emplace_back(p.row(j).transpose());
    std::string err;
    auto w = WaypointPath::create(t, points, &err);
    if (!w) throw py::value_error(err);
    s.reference.payload_path = std::make_shared<WaypointPath>(std::move(*w));
    return std::make_unique<References>(s);
  }
  /// Advances the formation filter to t (call it once per control period, as run does).
  void advance(double t) {
    if (!clock_.advance(t, &fault_)) throw std::runtime_error(gen_->describe(fault_));
  }

 private:
  static ReferenceGenerator make(const Scenario& s) {
    std::string err;
    auto g = ReferenceGenerator::create(s.reference, formation_geometry(s.model), s.constraints, &err);
    if (!g) throw py::value_error(err);
    return std::move(*g);
  }
  std::optional<ReferenceGenerator> gen_;  // before clock_, which keeps a reference to it
  FilterClock clock_;
  ReferenceFault fault_;
};

/// Measurement.<name>: a writable view, assignable from any array of the right shape.
template <class M>
void measurement_field(py::class_<Measurement>& c, const char* name, M Measurement::*field,
                       const char* doc) {
  c.def_property(
      name, [field](py::object self) { return view(self.cast<Measurement&>().*field, self, true); },
      [field, name](Measurement& m, py::handle v) { assign(name, v, m.*field); }, doc);
}

/// ReferenceSample.<name>: read-only views (a list of them for per-vehicle jets).
template <class J>
void reference_field(py::class_<ReferenceSample>& c, const char* name, J ReferenceSample::*field,
                     const char* doc) {
  c.def_property_readonly(
      name, [field](py::object self) { return view(self.cast<ReferenceSample&>().*field, self, false); },
      doc);
}
template <class J>
void reference_list(py::class_<ReferenceSample>& c, const char* name,
                    std::vector<J> ReferenceSample::*field, const char* doc) {
  c.def_property_readonly(
      name,
      [field](py::object self) {
        py::list out;
        for (auto& j : self.cast<ReferenceSample&>().*field) out.append(view(j, self, false));
        return out;
      },
      doc);
}

void bind_measurement(py::module_& m) {
  py::class_<Measurement> c(m, "Measurement",
                            "What the controller is given at a control instant (world frame; ZYX "
                            "Euler angles; body rates). Fields are writable numpy views.");
  c.def(py::init<int>(), py::arg("num_uavs"));
  c.def_readwrite("t", &Measurement::t, "time [s]");
  c.def_property_readonly("num_uavs", [](const Measurement& x) { return x.p_i.cols(); });
  measurement_field(c, "p_L", &Measurement::p_L, "payload position (3,) [m]");
  measurement_field(c, "v_L", &Measurement::v_L, "payload velocity (3,) [m/s]");
  measurement_field(c, "Theta_L", &Measurement::Theta_L, "payload (phi, theta, psi) (3,) [rad]");
  measurement_field(c, "w_L", &Measurement::w_L, "payload body rate (3,) [rad/s]");
  measurement_field(c, "p_i", &Measurement::p_i, "vehicle positions (3, N) [m]");
  measurement_field(c, "v_i", &Measurement::v_i, "vehicle velocities (3, N) [m/s]");
  measurement_field(c, "Theta_i", &Measurement::Theta_i, "vehicle (phi, theta, psi) (3, N) [rad]");
  measurement_field(c, "w_i", &Measurement::w_i, "vehicle body rates (3, N) [rad/s]");
  measurement_field(c, "n_i", &Measurement::n_i, "unit cable directions, world (3, N)");
}

void bind_reference_sample(py::module_& m) {
  py::class_<ReferenceSample> c(m, "ReferenceSample",
                                "The references at one time; each jet's column k is its k-th "
                                "time derivative. Read-only views.");
  c.def_readonly("t", &ReferenceSample::t);
  reference_field(c, "p_dL", &ReferenceSample::p_dL, "payload position (3, 5)");
  reference_field(c, "Theta_dL", &ReferenceSample::Theta_dL, "payload attitude (3, 5)");
  reference_list(c, "p_di", &ReferenceSample::p_di, "vehicle positions, N x (3, 5)");
  reference_list(c, "e_di", &ReferenceSample::e_di, "cable directions, N x (3, 5)");
  reference_list(c, "psi_di", &ReferenceSample::psi_di, "vehicle yaws, N x (1, 5)");
  reference_field(c, "Omega_dHL", &ReferenceSample::Omega_dHL, "bound of (11), (1, 5)");
  reference_field(c, "Omega_dHi", &ReferenceSample::Omega_dHi, "bound of (12), (1, 5)");
  reference_field(c, "Omega_Hij", &ReferenceSample::Omega_Hij, "upper bound of (13), (1, 5)");
  reference_field(c, "Omega_Wij", &ReferenceSample::Omega_Wij, "lower bound of (13), (1, 5)");
}

void bind_parts(py::module_& m) {
  py::class_<Plant>(m, "Plant")
      .def(py::init<const Scenario&>(), py::arg("scenario"))
      .def_property_readonly("num_uavs", &Plant::num_uavs)
      .def_property_readonly("t", &Plant::t)
      .def_property_readonly("state", &Plant::state, "State::x, 13 (N + 1) (a copy)")
      .def_property_readonly("taut", &Plant::taut)
      .def("measure", &Plant::measure)
      .def("advance", &Plant::advance, py::arg("F"), py::arg("tau"), py::arg("t_end"),
           py::arg("wind") = py::none())
      .def("tensions", &Plant::tensions);
  py::class_<FormationLoad>(m, "FormationLoad",
                            "A steady force (world, N) the balanced formation leans into: "
                            "f0 + f1 (t - t0) + f2 (t - t0)^2 / 2 (the corrected design's C14).")
      .def_readonly("t0", &FormationLoad::t0)
      .def_property_readonly("f0", [](const FormationLoad& l) { return Vec3(l.f0); })
      .def_property_readonly("f1", [](const FormationLoad& l) { return Vec3(l.f1); })
      .def_property_readonly("f2", [](const FormationLoad& l) { return Vec3(l.f2); });
  py::class_<PyController>(m, "Controller")
      .def(py::init<const Scenario&>(), py::arg("scenario"))
      .def("reset", &PyController::reset, py::arg("measurement"))
      .def("step", &PyController::step, py::arg("t"), py::arg("measurement"), py::arg("reference"))
      .def("formation_load", &PyController::formation_load, py::arg("t"),
           "The load for References.sample(t, load) at the next step (C14)")
      .def_property_readonly("num_uavs", [](const PyController& c) { return c.controller().num_uavs(); })
      .def_property_readonly("control_period",
                             [](const PyController& c) { return c.controller().control_period(); })
      .def_property_readonly("variant", [](const PyController& c) {
        return c.controller().variant() == ControllerVariant::kPrinted ? "printed" : "corrected";
      })
      .def_property_readonly("estimates", [](const PyController& c) { return Eigen::VectorXd(c.data().estimates); })
      .def_property_readonly("estimate_names", [](const PyController& c) {
        return estimate_names(c.controller().params(), c.controller().num_uavs());
      })
      .def_property_readonly("steps", [](const PyController& c) { return c.data().steps; })
      .def_property_readonly("d_eL", [](const PyController& c) { return c.data().output.d_eL; })
      .def_property_readonly("d_ei", [](const PyController& c) { return Eigen::VectorXd(c.data().output.d_ei); })
      .def_property_readonly("d_eij", [](const PyController& c) { return Eigen::VectorXd(c.data().output.d_eij); });
  py::class_<References>(m, "References")
      .def(py::init<const Scenario&>(), py::arg("scenario"))
      .def_static("from_waypoints", &References::from_waypoints, py::arg("scenario"),
                  py::arg("t"), py::arg("p"),
                  "The scenario's references with p_dL the C2 spline through the waypoints")
      .def("sample", &References::sample, py::arg("t"), py::arg("load") = py::none())
      .def("advance", &References::advance, py::arg("t"));
}

}  // namespace

void bind_loop(py::module_& m) {
  bind_measurement(m);
  bind_reference_sample(m);
  bind_parts(m);
}

}  // namespace cotrans::python
