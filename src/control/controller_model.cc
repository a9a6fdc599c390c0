// The controller as a const model and mutable data (include/cotrans/control/controller_model.h).
#include "cotrans/control/controller_model.h"

#include <cmath>
#include <string_view>
#include <utility>

#include <fmt/format.h>

namespace cotrans {

namespace {

Status invalid(std::string key, std::string message) {
  return {StatusCode::kInvalidArgument, std::move(key), std::move(message)};
}
Status size_mismatch(std::string key, long got, long want) {
  return {StatusCode::kSizeMismatch, std::move(key),
          fmt::format("has {} columns/entries; the team has {} vehicles", got, want)};
}

bool positive(double v) { return std::isfinite(v) && v > 0.0; }

// "K_2i: expects ..." or "K_1L must be ..." from resolve_controller_params: the key first.
Status params_status(const std::string& error) {
  const std::size_t cut = error.find_first_of(" :");
  if (cut == std::string::npos) return invalid("params", error);
  const std::size_t from = error[cut] == ':' ? cut + 2 : cut + 1;
  return invalid("params." + error.substr(0, cut),
                 from < error.size() ? error.substr(from) : error);
}

}  // namespace

Status check_known(const ControllerModel& k) {
  const int N = k.num_uavs;
  if (N < 3) return invalid("known.num_uavs", fmt::format("is {}; N >= 3 (Assumption 4)", N));
  if (!(std::isfinite(k.g) && k.g >= 0.0)) return invalid("known.g", "must be finite and >= 0");
  if (!positive(k.m_L)) return invalid("known.m_L", "must be finite and > 0");
  for (const auto& [key, v] : {std::pair{"known.m_i", &k.m_i}, std::pair{"known.l_i", &k.l_i},
                               std::pair{"known.F_Mi", &k.F_Mi}}) {
    if (v->size() != N) return size_mismatch(key, v->size(), N);
    for (int i = 0; i < N; ++i)
      if (!positive((*v)[i]))
        return invalid(fmt::format("{}[{}]", key, i), "must be finite and > 0");
  }
  if (k.r_i.cols() != N) return size_mismatch("known.r_i", k.r_i.cols(), N);
  if (!k.r_i.allFinite()) return invalid("known.r_i", "must be finite");
  if (k.rotor_level)
    for (const auto& [key, v] : {std::pair{"known.rotor_arm", &k.rotor_arm},
                                 std::pair{"known.rotor_thrust_factor", &k.rotor_thrust_factor},
                                 std::pair{"known.rotor_drag_factor", &k.rotor_drag_factor}}) {
      if (v->size() != N) return size_mismatch(key, v->size(), N);
      for (int i = 0; i < N; ++i)
        if (!positive((*v)[i]))
          return invalid(fmt::format("{}[{}]", key, i), "must be finite and > 0");
    }
  return Status::Ok();
}

std::optional<Controller> Controller::create(ControllerParams params, const ControllerModel& known,
                                             double control_rate, Status* status) {
  auto fail = [&](Status s) -> std::optional<Controller> {
    if (status) *status = std::move(s);
    return std::nullopt;
  };
  if (Status s = check_known(known); !s.ok()) return fail(std::move(s));
  if (!positive(control_rate))
    return fail(invalid("control_rate", fmt::format("must be finite and > 0 Hz (got {})", control_rate)));
  std::string error;
  if (!resolve_controller_params(params, known, &error)) return fail(params_status(error));
  if (const ControllerWorkspace ws(known); ws.rank_P < 6)
    return fail(invalid("known.r_i",
                        fmt::format("rank(P) = {} < 6 (Assumption 4): the attachment points "
                                    "cannot produce every payload force and moment",
                                    ws.rank_P)));
  Controller c(std::move(params), known, 1.0 / control_rate);
  std::string why;
  if (!c.IsValid(&why)) return fail(invalid("params", why));
  if (status) *status = Status::Ok();
  return c;
}

std::optional<Controller> Controller::with_defaults(ControllerVariant variant,
                                                    const ControllerModel& known,
                                                    double control_rate, Status* status) {
  return create(default_params(variant, known.num_uavs), known, control_rate, status);
}

bool Controller::IsValid(std::string* why) const {
  auto no = [&](std::string s) {
    if (why) *why = std::move(s);
    return false;
  };
  if (Status s = check_known(known_); !s.ok()) return no(s.to_string());
  if (!positive(Tc_)) return no("control_period: must be finite and > 0");
  // Resolving checks every gain and that every per-vehicle vector has N values (or one); a
  // resolved set passes unchanged. Anything else names its field.
  ControllerParams again = params_;
  std::string error;
  if (!resolve_controller_params(again, known_, &error)) return no(error);
  return true;
}

ControllerData::ControllerData(const Controller& c)
    : estimates(initial_estimates(c.params(), c.known(), Measurement(c.num_uavs()))),
      workspace(c.known()),
      output(c.params(), c.num_uavs()) {}

Status ControllerData::reset(const Controller& c, const Measurement& meas0) {
  const int N = c.num_uavs();
  if (meas0.Theta_i.cols() != N) return size_mismatch("measurement.Theta_i", meas0.Theta_i.cols(), N);
  if (estimates.size() != c.estimate_count() || workspace.num_uavs != N)
    return {StatusCode::kFailedPrecondition, "data",
            "was made for another controller (estimate vector or workspace of another size)"};
  estimates = initial_estimates(c.params(), c.known(), meas0);
  t = meas0.t;
  steps = 0;
  return Status::Ok();
}

namespace {

Status check_inputs(const Controller& c, const ControllerData& d, double t,
                    const Measurement& m, const ReferenceSample& r) {
  const long N = c.num_uavs();
  if (d.estimates.size() != c.estimate_count() || d.output.num_uavs() != N ||
      d.output.estimate_dot.size() != c.estimate_count() || d.workspace.num_uavs != N)
    return {StatusCode::kFailedPrecondition, "data",
            "was made for another controller (estimate vector, output or workspace of another "
            "size): make it with ControllerData(controller)"};
  if (!std::isfinite(t)) return invalid("t", "must be finite");
  if (t < d.t)
    return {StatusCode::kFailedPrecondition, "t",
            fmt::format("{} s is before the last step at {} s (call reset() to start again)", t,
                        d.t)};
  for (const auto& [key, cols] : {std::pair{"measurement.p_i", m.p_i.cols()},
                                  std::pair{"measurement.v_i", m.v_i.cols()},
                                  std::pair{"measurement.Theta_i", m.Theta_i.cols()},
                                  std::pair{"measurement.w_i", m.w_i.cols()},
                                  std::pair{"measurement.n_i", m.n_i.cols()}})
    if (cols != N) return size_mismatch(key, cols, N);
  for (const auto& [key, size] :
       {std::pair{"reference.p_di", r.p_di.size()}, std::pair{"reference.e_di", r.e_di.size()},
        std::pair{"reference.psi_di", r.psi_di.size()}, std::pair{"reference.T_ref", r.T_ref.size()}})
    if (static_cast<long>(size) != N) return size_mismatch(key, static_cast<long>(size), N);
  return Status::Ok();
}

}  // namespace

Status controller_step(const Controller& c, ControllerData& d, double t, const Measurement& meas,
                       const ReferenceSample& ref) {
  if (Status s = check_inputs(c, d, t, meas, ref); !s.ok()) return s;
  ControllerOutput& out = d.output;
  controller_step(c.params(), c.known(), ref, meas, d.estimates, d.workspace, out);
  if (!out.ok) {
    // The law's own refusal: outside a barrier's domain, rank(P) < 6 or a non-finite
    // intermediate, as the law classified it.
    return {out.failure_code, "state", out.failure};
  }
  if (!out.F.allFinite() || !out.tau.allFinite() || !out.estimate_dot.allFinite())
    return {StatusCode::kNumericalFailure, "output", "non-finite command"};
  // Forward Euler over the control period, exactly as simulate()'s ZOH loop.
  d.estimates.noalias() += c.control_period() * out.estimate_dot;
  d.t = t;
  ++d.steps;
  return Status::Ok();
}

FormationLoad formation_load(const Controller& c, const ControllerData& data, double t) {
  return formation_load(c.params(), data.estimates, c.num_uavs(), t);
}

}  // namespace cotrans
