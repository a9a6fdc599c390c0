// Controller parameters, the known model, measurement, estimate layout and the step
// dispatcher (Section IV of the paper; the printed law itself is in printed.cc).
#include "cotrans/control/controller.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "control/filters.h"
#include "cotrans/control/allocation.h"
#include "cotrans/control/corrected.h"
#include "cotrans/control/printed.h"

namespace cotrans {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Defaults that are not numbers (all NaN), named by what resolve_controller_params does:
constexpr double kDerived = kNaN;    ///< corrected: derive_corrected_defaults sets it
constexpr double kFromModel = kNaN;  ///< m_i of the known model (rho_hat_mi0)
constexpr double kNotUsed = kNaN;    ///< not a parameter of this variant

using ScalarMember = double ControllerParams::*;
using VectorMember = std::vector<double> ControllerParams::*;

/// One key: its name, its field, its check, and its default in each variant (per-vehicle
/// keys: the value of every vehicle). These tables are the one place defaults are written.
struct ScalarKey {
  std::string_view key;
  ScalarMember member;
  bool positive;     ///< Section IV requires > 0
  double printed;    ///< default of the printed variant: Section V's value
  double corrected;  ///< default of the corrected variant (docs/paper-notes.md)
};
struct VectorKey {
  std::string_view key;
  VectorMember member;
  bool positive;
  double printed, corrected;
};
struct SwitchKey {
  std::string_view key;
  bool Corrections::*member;
};

// Order: payload gains, per-vehicle gains, initial estimates, deadlock settings. The
// corrected variant changes the gains its corrections need (docs/paper-notes.md,
// "Corrected design", with the reason for each); kDerived scales with the team
// (docs/paper-notes.md, "Scale-free defaults": Section V's team gives the former fixed
// numbers to within the rounding of the rules).
constexpr ScalarKey kScalarGains[] = {
    {"K_1L", &ControllerParams::K_1L, true, 3.55, 1.0},
    {"K_2L", &ControllerParams::K_2L, true, 3.55, kDerived},
    {"K_3L", &ControllerParams::K_3L, true, 2.35, 2.35},
    {"K_4L", &ControllerParams::K_4L, true, 2.35, 4.0},
    {"eps_L", &ControllerParams::eps_L, true, 0.1, 0.1},
    {"n_delta1L", &ControllerParams::n_delta1L, true, 0.25, kDerived},
    {"sigma_delta1L", &ControllerParams::sigma_delta1L, true, 0.1, 0.1},
    {"n_rhoJL", &ControllerParams::n_rhoJL, true, 0.25, kDerived},
    {"sigma_rhoJL", &ControllerParams::sigma_rhoJL, true, 0.1, 0.1},
    {"n_zetaL", &ControllerParams::n_zetaL, true, 0.25, 0.25},
    {"sigma_zetaL", &ControllerParams::sigma_zetaL, true, 0.1, 0.1},
    {"n_delta2L", &ControllerParams::n_delta2L, true, 0.25, 0.25},
    {"sigma_delta2L", &ControllerParams::sigma_delta2L, true, 0.1, 0.1},
};
constexpr VectorKey kVectorGains[] = {
    {"K_ei", &ControllerParams::K_ei, true, 3.15, 1.5},
    {"K_eij", &ControllerParams::K_eij, true, 0.45, 1.0},
    {"K_2i", &ControllerParams::K_2i, true, 3.15, 6.0},   // Section V's K_vi
    {"K_3i", &ControllerParams::K_3i, true, 0.75, 12.0},  // Section V's K_Theta_i
    {"K_4i", &ControllerParams::K_4i, true, 1.2, 24.0},   // Section V's K_omega_i
    {"nu_i", &ControllerParams::nu_i, true, 0.5, 0.5},    // Section V's v_i; unused while C6 is on
    {"eps_i", &ControllerParams::eps_i, true, 0.1, 0.1},
    {"n_deltai", &ControllerParams::n_deltai, true, 0.15, 0.15},
    {"sigma_deltai", &ControllerParams::sigma_deltai, true, 0.05, 0.05},
    {"n_rhomi", &ControllerParams::n_rhomi, true, 0.1, kDerived},  // 0.005 m_i
    {"sigma_rhomi", &ControllerParams::sigma_rhomi, true, 0.01, 0.01},
    {"n_rhoJi", &ControllerParams::n_rhoJi, true, 0.15, kDerived},
    {"sigma_rhoJi", &ControllerParams::sigma_rhoJi, true, 0.05, 0.05},
    {"n_zetai", &ControllerParams::n_zetai, true, 0.15, 0.15},
    {"sigma_zetai", &ControllerParams::sigma_zetai, true, 0.05, 0.05},
};
// The corrected variant's own settings (docs/paper-notes.md, "Corrected design").
constexpr ScalarKey kScalarCorrected[] = {
    {"kappa_L", &ControllerParams::kappa_L, true, kNotUsed, kDerived},
    {"v_max_L", &ControllerParams::v_max_L, true, kNotUsed, 3.0},
    {"a_br_L", &ControllerParams::a_br_L, true, kNotUsed, kDerived},
    {"a_max_L", &ControllerParams::a_max_L, true, kNotUsed, kDerived},
    {"rho_JL_min", &ControllerParams::rho_JL_min, true, kNotUsed, kDerived},
    {"rho_JL_max", &ControllerParams::rho_JL_max, true, kNotUsed, kDerived},
    // C11: above the position loops, below the attitude loop.
    {"omega_ffL", &ControllerParams::omega_ffL, true, kNotUsed, 10.0},
    {"omega_IL", &ControllerParams::omega_IL, true, kNotUsed, kDerived},
    {"barrier_margin", &ControllerParams::barrier_margin, true, kNotUsed, 0.05},
    {"omega_lean", &ControllerParams::omega_lean, true, kNotUsed, kDerived},
    // C16: a force across a cable costs 30 times one along it (the ablation's plateau,
    // docs/paper-notes.md, C16).
    {"beta_across", &ControllerParams::beta_across, true, kNotUsed, 30.0},
};
// Not constexpr for C3's bound 1/(1 - tanh^2 1) alone (tanh is not constexpr in C++17).
const VectorKey kVectorCorrected[] = {
    {"kappa_i", &ControllerParams::kappa_i, true, kNotUsed, 0.005},
    {"v_max_i", &ControllerParams::v_max_i, true, kNotUsed, 3.0},
    {"a_br_i", &ControllerParams::a_br_i, true, kNotUsed, kDerived},
    {"a_max_i", &ControllerParams::a_max_i, true, kNotUsed, kDerived},
    {"rho_mi_max_ratio", &ControllerParams::rho_mi_max_ratio, true, kNotUsed,
     1.0 / (1.0 - std::tanh(1.0) * std::tanh(1.0))},
    {"tilt_max_i", &ControllerParams::tilt_max_i, true, kNotUsed, 1.0},
    {"u_min_i", &ControllerParams::u_min_i, true, kNotUsed, 0.2},
    {"omega_fi", &ControllerParams::omega_fi, true, kNotUsed, 40.0},
    {"zeta_fi", &ControllerParams::zeta_fi, true, kNotUsed, 1.0},
    {"rho_Ji_min", &ControllerParams::rho_Ji_min, true, kNotUsed, kDerived},
    {"rho_Ji_max", &ControllerParams::rho_Ji_max, true, kNotUsed, kDerived},
    {"k_sw_i", &ControllerParams::k_sw_i, true, kNotUsed, kDerived},
    {"gamma_Ji", &ControllerParams::gamma_Ji, true, kNotUsed, 5.0},
    {"lambda_Ji", &ControllerParams::lambda_Ji, true, kNotUsed, 20.0},
    {"y0_Ji", &ControllerParams::y0_Ji, true, kNotUsed, 1.0},
    {"omega_Ii", &ControllerParams::omega_Ii, true, kNotUsed, kDerived},
    {"omega_sw_i", &ControllerParams::omega_sw_i, true, kNotUsed, kDerived},
    {"omega_slot_i", &ControllerParams::omega_slot_i, true, kNotUsed, kDerived},
};
/// Switches of the corrections, 1 = on, 0 = the printed equation (Corrections holds their
/// default: on).
constexpr SwitchKey kSwitches[] = {
    {"use_C1", &Corrections::certainty_equivalence_thrust},
    {"use_C2", &Corrections::weighted_barrier_cross_terms},
    {"use_C3", &Corrections::projected_mass_estimate},
    {"use_C4", &Corrections::superposed_kinematic_laws},
    {"use_C5", &Corrections::formation_tensions},
    {"use_C6", &Corrections::attitude_command_filter},
    {"use_C7", &Corrections::speed_caps},
    {"use_C8", &Corrections::certainty_equivalence_payload_torque},
    {"use_C9", &Corrections::swing_damping},
    {"use_C10", &Corrections::composite_inertia_adaptation},
    {"use_C11", &Corrections::filtered_path_feedforward},
    {"use_C12", &Corrections::steady_force_estimates},
    {"use_C13", &Corrections::funnel_projection},
    {"use_C14", &Corrections::leaning_formation},
    {"use_C15", &Corrections::swing_washout},
    {"use_C16", &Corrections::along_cable_allocation},
    {"use_C17", &Corrections::swing_moves_slot},
};
constexpr ScalarKey kScalarEstimates[] = {
    {"delta_hat_1L0", &ControllerParams::delta_hat_1L0, false, 0.0, 0.0},
    {"rho_hat_JL0", &ControllerParams::rho_hat_JL0, false, 1.0, kDerived},
    {"zeta_hat_L0", &ControllerParams::zeta_hat_L0, false, 0.0, 0.0},
    {"delta_hat_2L0", &ControllerParams::delta_hat_2L0, false, 0.0, 0.0},
};
constexpr VectorKey kVectorEstimates[] = {
    {"delta_hat_i0", &ControllerParams::delta_hat_i0, false, 0.0, 0.0},
    {"rho_hat_mi0", &ControllerParams::rho_hat_mi0, false, kFromModel, kFromModel},
    {"rho_hat_Ji0", &ControllerParams::rho_hat_Ji0, false, 1.0, kDerived},
    {"zeta_hat_i0", &ControllerParams::zeta_hat_i0, false, 0.0, 0.0},
};
constexpr ScalarKey kScalarDeadlock[] = {
    {"deadlock_threshold", &ControllerParams::deadlock_threshold, true, 1e-6, 1e-6},
    {"deadlock_bracket_tol", &ControllerParams::deadlock_bracket_tol, true, 1e-9, 1e-9},
};

void set_error(std::string* error, std::string msg) {
  if (error) *error = std::move(msg);
}

template <class Key>
double default_of(const Key& k, ControllerVariant variant) {
  return variant == ControllerVariant::kCorrected ? k.corrected : k.printed;
}

}  // namespace

ControllerParams default_params(ControllerVariant variant, int num_uavs) {
  ControllerParams p;  // every number not set (NaN), every correction on
  p.variant = variant;
  const auto n = static_cast<std::size_t>(num_uavs > 0 ? num_uavs : 0);
  auto scalars = [&](const auto& table) {
    for (const ScalarKey& k : table) p.*(k.member) = default_of(k, variant);
  };
  auto vectors = [&](const auto& table) {
    for (const VectorKey& k : table) (p.*(k.member)).assign(n, default_of(k, variant));
  };
  scalars(kScalarGains);
  vectors(kVectorGains);
  scalars(kScalarEstimates);
  vectors(kVectorEstimates);
  scalars(kScalarDeadlock);
  scalars(kScalarCorrected);
  vectors(kVectorCorrected);
  return p;
}

namespace {

/// The corrected variant's scale-free defaults, one rule at a time (docs/paper-notes.md,
/// "Scale-free defaults"): a NaN entry is set from the team's physics and its key appended
/// once to params.derived; a finite value (given) is kept.
class Derivation {
 public:
  Derivation(ControllerParams& params, const ControllerModel& known)
      : p(params), model(known), N(known.num_uavs), g(known.g > 0.0 ? known.g : 9.81) {}

  ControllerParams& p;
  const ControllerModel& model;
  const int N;
  const double g;

  void scalar(double& v, std::string_view key, double value) {
    if (std::isnan(v)) {
      v = value;
      mark(key);
    }
  }
  /// value_of(i) for every NaN entry of v (one value is replicated to N first).
  template <class ValueOf>
  void vector(std::vector<double>& v, std::string_view key, ValueOf value_of) {
    if (v.size() == 1) v.assign(static_cast<std::size_t>(N), v[0]);
    if (static_cast<int>(v.size()) != N) return;  // reported by resolve_controller_params
    bool any = false;
    for (int i = 0; i < N; ++i)
      if (std::isnan(v[static_cast<std::size_t>(i)])) {
        v[static_cast<std::size_t>(i)] = value_of(i);
        any = true;
      }
    if (any) mark(key);
  }

 private:
  void mark(std::string_view key) {
    for (const std::string& k : p.derived)
      if (k == key) return;
    p.derived.emplace_back(key);
  }
};

constexpr double kPriorRange = 30.0;  // projection interval [prior / 30, 30 prior]

/// C6: rho_hat_Ji0 and its projection interval. A quadrotor's roll/pitch inertia ~ m a^2 / 3
/// with its arm a; without the arm, Section V's prior 0.05 kg m^2 scaled by (m / 1 kg)^2, as
/// real vehicles scale (a Crazyflie's 27 g and 1.4e-5 kg m^2 to a 1.5 kg Iris's 0.029 kg m^2
/// is m^1.9; docs/paper-notes.md, "Scale-free defaults").
void derive_vehicle_inertia_priors(Derivation& d) {
  ControllerParams& p = d.p;
  const ControllerModel& model = d.model;
  auto J_i_prior = [&](int i) {
    const double m = model.m_i[i];
    const double a = model.rotor_arm.size() == d.N ? model.rotor_arm[i] : 0.0;
    return a > 0.0 ? m * a * a / 3.0 : 0.05 * m * m;
  };
  d.vector(p.rho_hat_Ji0, "rho_hat_Ji0", J_i_prior);
  d.vector(p.rho_Ji_min, "rho_Ji_min",
           [&](int i) { return p.rho_hat_Ji0[static_cast<std::size_t>(i)] / kPriorRange; });
  d.vector(p.rho_Ji_max, "rho_Ji_max",
           [&](int i) { return p.rho_hat_Ji0[static_cast<std::size_t>(i)] * kPriorRange; });
}

/// C8: rho_hat_JL0 and its projection interval: the isotropic part of the shape's solid when
/// known, else a uniform solid whose surface carries the attachment points (box: J_zz =
/// m rho^2 / 3 at corner radius rho).
void derive_payload_inertia_prior(Derivation& d) {
  ControllerParams& p = d.p;
  const ControllerModel& model = d.model;
  double J_L = 0.0;
  if (model.J_L_prior.allFinite() && model.J_L_prior.trace() > 0.0) {
    J_L = model.J_L_prior.trace() / 3.0;
  } else {
    const Vec3 c = model.r_i.rowwise().mean();
    J_L = model.m_L * (model.r_i.colwise() - c).colwise().squaredNorm().mean() / 3.0;
  }
  if (!(J_L > 0.0)) J_L = 0.1 * model.m_L;
  d.scalar(p.rho_hat_JL0, "rho_hat_JL0", J_L);
  d.scalar(p.rho_JL_min, "rho_JL_min", p.rho_hat_JL0 / kPriorRange);
  d.scalar(p.rho_JL_max, "rho_JL_max", p.rho_hat_JL0 * kPriorRange);
}

/// Gradient gains of C6 / C8 (rho_dot = -n s^T a_r, units kg m^2 s^2): proportional to the
/// prior, so that the relative rate rho_dot / rho is the same for any scale (Section V's
/// former n_rhoJi = 0.15 at the prior 0.05, n_rhoJL = 0.25 at 0.5).
void derive_inertia_gradient_gains(Derivation& d) {
  ControllerParams& p = d.p;
  // The vehicles' gradient gain is a tenth of that (0.3 prior, Section V 0.015). It acts
  // only with C10 off: C10 replaces the gradient, which under a sensing delay raised the
  // estimate and the attitude loop's gain until the loop diverged (docs/paper-notes.md, C10).
  d.vector(p.n_rhoJi, "n_rhoJi",
           [&](int i) { return 0.3 * p.rho_hat_Ji0[static_cast<std::size_t>(i)]; });
  // The payload's gradient law has no regressor to correct it (the tensions are not
  // measured): on Section V's payload with J_L x 0.1 it carried a correct prior 0.02 to its
  // bound 0.6 within 4 s (and the yaw loop into oscillation), so it is kept slow: the
  // estimate stays near the prior from the team's geometry.
  d.scalar(p.n_rhoJL, "n_rhoJL", 0.01 * p.rho_hat_JL0);
}

/// C7: acceleration caps from the thrust margin. A vehicle carrying its share m_L / N of the
/// payload has F_Mi / (m_i + m_L / N) - g to accelerate with; the payload the team's margin.
void derive_acceleration_caps(Derivation& d) {
  ControllerParams& p = d.p;
  const ControllerModel& model = d.model;
  const double g = d.g;
  auto margin_i = [&](int i) {
    const double m = model.m_i[i] + model.m_L / d.N;
    return std::max(model.F_Mi[i] / m - g, 0.05 * g);
  };
  d.vector(p.a_max_i, "a_max_i", [&](int i) { return std::min(6.0, 0.3 * margin_i(i)); });
  d.vector(p.a_br_i, "a_br_i", [&](int i) { return std::min(4.0, 0.2 * margin_i(i)); });
  const double team_mass = model.m_L + model.m_i.sum();
  const double margin_L = std::max(model.F_Mi.sum() / team_mass - g, 0.05 * g);
  d.scalar(p.a_max_L, "a_max_L", std::min(4.0, 0.2 * margin_L));
  d.scalar(p.a_br_L, "a_br_L", std::min(4.0, 0.2 * margin_L));
}

/// Gains that are masses per time. The payload's translational loop (21) is written in
/// forces: K_2L z_2L, kappa_L eta deta/dd E_L and the bound delta_hat_1L (in N) scale with
/// m_L (Section V's 6, 0.02, 0.25 at m_L = 2 kg): the loop's rate K_2L / m_L = 3 1/s for any
/// payload. (Fixed, a 55 g payload's loop ran at 110 1/s, faster than the UAVs that must
/// deliver its forces, and its cables went slack.) C3's rho_hat_mi (a mass) adapts at
/// rho_dot = n z_2^T u_bar: n in kg s^2 / m^2, so n scales with m_i for the same relative rate.
void derive_mass_scaled_gains(Derivation& d) {
  ControllerParams& p = d.p;
  const ControllerModel& model = d.model;
  d.vector(p.n_rhomi, "n_rhomi", [&](int i) { return 0.005 * model.m_i[i]; });
  d.scalar(p.K_2L, "K_2L", 3.0 * model.m_L);
  d.scalar(p.kappa_L, "kappa_L", 0.01 * model.m_L);
  d.scalar(p.n_delta1L, "n_delta1L", 0.125 * model.m_L);
}

/// Rates of C12's estimates, C14's lean filter, C9's swing damping and C15's washout.
void derive_rates(Derivation& d) {
  ControllerParams& p = d.p;
  const ControllerModel& model = d.model;
  const double g = d.g;
  // C12: each steady-force estimate integrates its loop's velocity feedback at a sixth of
  // that loop's rate (K_2L / m_L for the payload, K_2i for a vehicle), so the integral
  // action settles a steady force well inside the loop's bandwidth without a resonance.
  d.scalar(p.omega_IL, "omega_IL", p.K_2L / model.m_L / 6.0);
  d.vector(p.omega_Ii, "omega_Ii", [&](int i) {
    // K_2i is validated after this (a wrong size is reported by resolve_controller_params):
    // read it only where it has an entry for vehicle i.
    const std::vector<double>& K = p.K_2i;
    const std::size_t n = K.size(), k = n == 1 ? 0 : static_cast<std::size_t>(i);
    return k < n ? K[k] / 6.0 : 1.0;
  });
  // C14: the formation leans at half the slowest pendulum frequency sqrt(g / l_max): moving
  // the vehicles' slots near the frequency at which the payload swings under them pumped
  // that swing (at 2 rad/s, Section V's sqrt(g / 2.5 m) = 1.98 rad/s, light payloads
  // oscillated in a 4.5 s cycle and crossed (11) at 9-10 s).
  if (model.l_i.size() > 0)
    d.scalar(p.omega_lean, "omega_lean", 0.5 * std::sqrt(g / model.l_i.maxCoeff()));
  // C9, swing damping: zeta = k_sw sqrt(g / l) / 2 = 1/2.
  d.vector(p.k_sw_i, "k_sw_i", [&](int i) { return std::sqrt(model.l_i[i] / g); });
  // C15: the washout hands the cable-direction difference over to C14 at C14's own
  // bandwidth, half the pendulum frequency: slower differences are the lean's to take up
  // (a steady force), faster ones are swing (the damping keeps a phase lead of atan(1/2)
  // = 27 deg at the pendulum frequency).
  d.vector(p.omega_sw_i, "omega_sw_i", [&](int i) { return 0.5 * std::sqrt(g / model.l_i[i]); });
  // C17: the slot offset leaks back at a quarter of C15's corner.
  d.vector(p.omega_slot_i, "omega_slot_i", [&](int i) { return 0.125 * std::sqrt(g / model.l_i[i]); });
}

}  // namespace

void derive_corrected_defaults(ControllerParams& p, const ControllerModel& model) {
  if (model.num_uavs <= 0) return;
  Derivation d(p, model);
  derive_vehicle_inertia_priors(d);
  derive_payload_inertia_prior(d);
  derive_inertia_gradient_gains(d);
  derive_acceleration_caps(d);
  derive_mass_scaled_gains(d);
  derive_rates(d);
}

bool set_controller_param(ControllerParams& params, std::string_view key,
                          const std::vector<double>& values, int num_uavs,
                          std::string* error) {
  auto one_value = [&]() {
    if (values.size() == 1) return true;
    set_error(error,
              std::string(key) + ": expects one value, got " + std::to_string(values.size()));
    return false;
  };
  auto scalar = [&](const ScalarKey& k) {
    if (!one_value()) return false;
    params.*(k.member) = values[0];
    return true;
  };
  auto vector = [&](const VectorKey& k) {
    if (values.size() == 1) {
      (params.*(k.member)).assign(static_cast<std::size_t>(num_uavs), values[0]);
      return true;
    }
    if (static_cast<int>(values.size()) == num_uavs) {
      params.*(k.member) = values;
      return true;
    }
    set_error(error, std::string(key) + ": expects one value or " + std::to_string(num_uavs) +
                         " (one per vehicle), got " + std::to_string(values.size()));
    return false;
  };
  auto on_off = [&](const SwitchKey& k) {
    if (!one_value()) return false;
    if (values[0] != 0.0 && values[0] != 1.0) {
      set_error(error, std::string(key) + " must be 0 (off) or 1 (on)");
      return false;
    }
    params.corrections.*(k.member) = values[0] == 1.0;
    return true;
  };
  for (const auto& k : kScalarGains)
    if (k.key == key) return scalar(k);
  for (const auto& k : kScalarEstimates)
    if (k.key == key) return scalar(k);
  for (const auto& k : kScalarDeadlock)
    if (k.key == key) return scalar(k);
  for (const auto& k : kScalarCorrected)
    if (k.key == key) return scalar(k);
  for (const auto& k : kSwitches)
    if (k.key == key) return on_off(k);
  for (const auto& k : kVectorCorrected)
    if (k.key == key) return vector(k);
  for (const auto& k : kVectorGains)
    if (k.key == key) return vector(k);
  for (const auto& k : kVectorEstimates)
    if (k.key == key) return vector(k);
  set_error(error, "unknown controller parameter '" + std::string(key) + "'");
  return false;
}

void for_each_controller_param(
    const ControllerParams& params,
    const std::function<void(std::string_view, const std::vector<double>&)>& visit) {
  for (const auto& k : kScalarGains) visit(k.key, {params.*(k.member)});
  for (const auto& k : kVectorGains) visit(k.key, params.*(k.member));
  for (const auto& k : kScalarEstimates) visit(k.key, {params.*(k.member)});
  for (const auto& k : kVectorEstimates) visit(k.key, params.*(k.member));
  for (const auto& k : kScalarDeadlock) visit(k.key, {params.*(k.member)});
  if (params.variant == ControllerVariant::kCorrected) {
    for (const auto& k : kSwitches) visit(k.key, {params.corrections.*(k.member) ? 1.0 : 0.0});
    for (const auto& k : kScalarCorrected) visit(k.key, {params.*(k.member)});
    for (const auto& k : kVectorCorrected) visit(k.key, params.*(k.member));
  }
}

namespace {

/// Why `key` = v is refused, or "" (NaN: not set; otherwise finite, and > 0 if positive).
std::string value_error(std::string_view key, double v, bool positive) {
  if (std::isnan(v))
    return std::string(key) +
           " is not set (NaN): start from default_params(variant, N), the variant's defaults";
  if (!std::isfinite(v) || (positive && !(v > 0.0)))
    return std::string(key) + (positive ? " must be finite and > 0" : " must be finite");
  return "";
}

template <std::size_t n>
bool check_scalars(const ControllerParams& params, const ScalarKey (&table)[n],
                   std::string* error) {
  for (const ScalarKey& k : table) {
    std::string why = value_error(k.key, params.*(k.member), k.positive);
    if (!why.empty()) {
      set_error(error, std::move(why));
      return false;
    }
  }
  return true;
}

/// Replicates one value to N and checks size and values; allow_nan: NaN entries pass
/// (rho_hat_mi0's "m_i of the known model").
bool fix_vector(ControllerParams& params, const VectorKey& k, int N, bool allow_nan,
                std::string* error) {
  auto& v = params.*(k.member);
  if (v.size() == 1) v.assign(static_cast<std::size_t>(N), v[0]);
  if (static_cast<int>(v.size()) != N) {
    set_error(error, std::string(k.key) + ": expects one value or " + std::to_string(N) +
                         ", has " + std::to_string(v.size()));
    return false;
  }
  for (double x : v) {
    if (allow_nan && std::isnan(x)) continue;
    std::string why = value_error(k.key, x, k.positive);
    if (!why.empty()) {
      set_error(error, std::move(why));
      return false;
    }
  }
  return true;
}

/// The corrected variant's relations between its payload settings.
bool check_payload_relations(const ControllerParams& params, std::string* error) {
  if (!(params.barrier_margin < 0.5)) {
    set_error(error, "barrier_margin must be below 0.5 (a fraction of each funnel's width)");
    return false;
  }
  if (!(params.rho_JL_min < params.rho_JL_max)) {
    set_error(error, "rho_JL_min must be below rho_JL_max");
    return false;
  }
  return true;
}

/// The corrected variant's relations between its per-vehicle settings (sized N).
bool check_vehicle_relations(const ControllerParams& params, int N, std::string* error) {
  for (int i = 0; i < N; ++i) {
    if (!(params.rho_Ji_min[i] < params.rho_Ji_max[i])) {
      set_error(error, "rho_Ji_min must be below rho_Ji_max");
      return false;
    }
    if (!(params.rho_mi_max_ratio[i] >= 1.0)) {
      set_error(error, "rho_mi_max_ratio must be >= 1 (rho_mi = 1/b_mi >= m_i, (40))");
      return false;
    }
    if (!(params.tilt_max_i[i] < 1.5)) {
      set_error(error, "tilt_max_i must be below 1.5 rad (attitudes stay in (-pi/2, pi/2))");
      return false;
    }
  }
  return true;
}

}  // namespace

bool resolve_controller_params(ControllerParams& params, const ControllerModel& model,
                               std::string* error) {
  const int N = model.num_uavs;
  const bool corrected = params.variant == ControllerVariant::kCorrected;
  if (corrected) derive_corrected_defaults(params, model);
  if (!check_scalars(params, kScalarGains, error) ||
      !check_scalars(params, kScalarDeadlock, error))
    return false;
  if (corrected && (!check_scalars(params, kScalarCorrected, error) ||
                    !check_payload_relations(params, error)))
    return false;
  if (!check_scalars(params, kScalarEstimates, error)) return false;
  for (const auto& k : kVectorGains)
    if (!fix_vector(params, k, N, false, error)) return false;
  for (const auto& k : kVectorEstimates)
    if (!fix_vector(params, k, N, k.member == &ControllerParams::rho_hat_mi0, error))
      return false;
  for (int i = 0; i < N; ++i)
    if (std::isnan(params.rho_hat_mi0[i])) params.rho_hat_mi0[i] = model.m_i[i];
  if (!corrected) return true;
  for (const auto& k : kVectorCorrected)
    if (!fix_vector(params, k, N, false, error)) return false;
  return check_vehicle_relations(params, N, error);
}

Measurement::Measurement(int num_uavs)
    : p_i(Eigen::Matrix3Xd::Zero(3, num_uavs)),
      v_i(Eigen::Matrix3Xd::Zero(3, num_uavs)),
      Theta_i(Eigen::Matrix3Xd::Zero(3, num_uavs)),
      w_i(Eigen::Matrix3Xd::Zero(3, num_uavs)),
      n_i(Eigen::Matrix3Xd::Zero(3, num_uavs)) {}

std::vector<std::string> estimate_names(int num_uavs) {
  std::vector<std::string> names = {"delta_hat_1L", "rho_hat_JL", "zeta_hat_L", "delta_hat_2L"};
  for (int i = 1; i <= num_uavs; ++i) {
    const std::string s = std::to_string(i);
    names.push_back("delta_hat_" + s);
    names.push_back("rho_hat_m" + s);
    names.push_back("rho_hat_J" + s);
    names.push_back("zeta_hat_" + s);
  }
  return names;
}

std::vector<std::string> estimate_names(const ControllerParams& params, int num_uavs) {
  std::vector<std::string> names = estimate_names(num_uavs);
  if (params.variant == ControllerVariant::kCorrected) {
    for (int i = 1; i <= num_uavs; ++i) {
      const std::string s = std::to_string(i);
      names.push_back("phi_f" + s);
      names.push_back("theta_f" + s);
      names.push_back("phi_dot_f" + s);
      names.push_back("theta_dot_f" + s);
      for (const char* a : {"x", "y", "z"}) names.push_back(std::string("w") + a + "_f" + s);
      for (const char* a : {"x", "y", "z"}) names.push_back(std::string("tau") + a + "_f" + s);
    }
    for (const char* a : {"x", "y", "z"}) names.push_back(std::string("v") + a + "L_ff");
    for (const char* a : {"x", "y", "z"}) names.push_back(std::string("a") + a + "L_ff");
    for (const char* a : {"x", "y", "z"}) names.push_back(std::string("d") + a + "_hat_L");
    for (int i = 1; i <= num_uavs; ++i)
      for (const char* a : {"x", "y", "z"})
        names.push_back(std::string("d") + a + "_hat_" + std::to_string(i));
    for (const char* a : {"x", "y", "z"}) names.push_back(std::string("f") + a + "_lean");
    for (const char* a : {"x", "y", "z"}) names.push_back(std::string("f") + a + "_dot_lean");
    for (int i = 1; i <= num_uavs; ++i)
      for (const char* a : {"x", "y", "z"})
        names.push_back(std::string("n") + a + "_mean_" + std::to_string(i));
    for (int i = 1; i <= num_uavs; ++i)
      for (const char* a : {"x", "y", "z"})
        names.push_back(std::string("q") + a + "_slot_" + std::to_string(i));
  }
  return names;
}

bool leans_formation(const ControllerParams& p) {
  return p.variant == ControllerVariant::kCorrected && p.corrections.steady_force_estimates &&
         p.corrections.leaning_formation;
}

FormationLoad formation_load(const ControllerParams& p, const Eigen::VectorXd& x, int N,
                             double t) {
  FormationLoad load;
  load.t0 = t;
  if (!leans_formation(p) || x.size() != est::size_corrected(N)) return load;
  const double w = p.omega_lean;
  load.f0 = x.segment<3>(est::lean(est::kLeanF, N));
  load.f1 = x.segment<3>(est::lean(est::kLeanFDot, N));
  const Vec3 d_hat_L = x.segment<3>(est::disturbance_L(0, N));
  load.f2 = critically_damped_accel(d_hat_L, load.f0, load.f1, w);  // the law of corrected.cc
  return load;
}

int estimate_count(const ControllerParams& params, int num_uavs) {
  return params.variant == ControllerVariant::kCorrected ? est::size_corrected(num_uavs)
                                                         : est::size(num_uavs);
}

Eigen::VectorXd initial_estimates(const ControllerParams& p, const ControllerModel& model,
                                  const Measurement& meas0) {
  const int N = model.num_uavs;
  const Eigen::VectorXd base = initial_estimates(p, model);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(estimate_count(p, N));
  x.head(base.size()) = base;
  if (p.variant == ControllerVariant::kCorrected && meas0.Theta_i.cols() == N) {
    for (int i = 0; i < N; ++i) {
      x[est::filter(i, est::kPhiF, N)] = meas0.Theta_i(0, i);
      x[est::filter(i, est::kThetaF, N)] = meas0.Theta_i(1, i);
      for (int a = 0; a < 3; ++a) x[est::filter(i, est::kWf + a, N)] = meas0.w_i(a, i);
    }
    // C11: the feedforward starts at the payload's measured velocity, at rest in acceleration.
    for (int a = 0; a < 3; ++a) x[est::feedforward(est::kVf + a, N)] = meas0.v_L(a);
  }
  return x;
}

Eigen::VectorXd initial_estimates(const ControllerParams& p, const ControllerModel& model) {
  const int N = model.num_uavs;
  // The variant's layout: the corrected variant's command filters start level (zero roll,
  // pitch and rates) here; the three-argument overload starts them at the measured attitude.
  Eigen::VectorXd x = Eigen::VectorXd::Zero(estimate_count(p, N));
  x[est::kDelta1L] = p.delta_hat_1L0;
  x[est::kRhoJL] = p.rho_hat_JL0;
  x[est::kZetaL] = p.zeta_hat_L0;
  x[est::kDelta2L] = p.delta_hat_2L0;
  auto at = [](const std::vector<double>& v, int i, double fallback) {
    if (v.empty()) return fallback;
    const double x = v.size() == 1 ? v[0] : v.at(static_cast<std::size_t>(i));
    return std::isnan(x) ? fallback : x;
  };
  for (int i = 0; i < N; ++i) {
    x[est::uav(i, est::kDeltai)] = at(p.delta_hat_i0, i, 0.0);
    x[est::uav(i, est::kRhomi)] = at(p.rho_hat_mi0, i, model.m_i[i]);
    x[est::uav(i, est::kRhoJi)] = at(p.rho_hat_Ji0, i, 1.0);
    x[est::uav(i, est::kZetai)] = at(p.zeta_hat_i0, i, 0.0);
  }
  return x;
}

ControllerOutput::ControllerOutput(const ControllerParams& params, int N)
    : ControllerOutput(N, estimate_count(params, N)) {}

ControllerOutput::ControllerOutput(int N, int estimate_count)
    : F(Eigen::VectorXd::Zero(N)),
      tau(Eigen::Matrix3Xd::Zero(3, N)),
      rotor_speed(Eigen::Matrix4Xd::Zero(4, N)),
      estimate_dot(Eigen::VectorXd::Zero(estimate_count)),
      d_ei(Eigen::VectorXd::Zero(N)),
      eta_ei(Eigen::VectorXd::Zero(N)),
      d_eij(Eigen::VectorXd::Zero(num_pairs(N))),
      eta_eij(Eigen::VectorXd::Zero(num_pairs(N))),
      theta_ij(Eigen::VectorXd::Zero(num_pairs(N))),
      E_norm(Eigen::VectorXd::Zero(N)),
      deadlock(static_cast<std::size_t>(N), 0),
      T_d(Eigen::Matrix3Xd::Zero(3, N)),
      T_d_norm(Eigen::VectorXd::Zero(N)),
      alpha_pi(Eigen::Matrix3Xd::Zero(3, N)),
      alpha_dot_pi(Eigen::Matrix3Xd::Zero(3, N)),
      z_2i(Eigen::Matrix3Xd::Zero(3, N)),
      u_i(Eigen::Matrix3Xd::Zero(3, N)),
      Theta_di(Eigen::Matrix3Xd::Zero(3, N)),
      z_3i(Eigen::Matrix3Xd::Zero(3, N)),
      z_4i(Eigen::Matrix3Xd::Zero(3, N)),
      Xi_i(Eigen::VectorXd::Zero(N)),
      Theta_ci(Eigen::Matrix3Xd::Zero(3, N)) {}

ControllerWorkspace::ControllerWorkspace(const ControllerModel& model)
    : num_uavs(model.num_uavs),
      t(Eigen::VectorXd::Zero(3 * model.num_uavs)),
      E(Eigen::Matrix3Xd::Zero(3, model.num_uavs)),
      E_dot(Eigen::Matrix3Xd::Zero(3, model.num_uavs)),
      bracket(Eigen::VectorXd::Zero(model.num_uavs)),
      bracket_dot(Eigen::VectorXd::Zero(model.num_uavs)),
      t_ref(Eigen::VectorXd::Zero(3 * model.num_uavs)),
      u_ref(Eigen::Matrix3Xd::Zero(3, model.num_uavs)),
      f_sep(Eigen::Matrix3Xd::Zero(3, model.num_uavs)),
      f_sep_dot(Eigen::Matrix3Xd::Zero(3, model.num_uavs)),
      pair_n(Eigen::Matrix3Xd::Zero(3, num_pairs(model.num_uavs))),
      pair_n_dot(Eigen::Matrix3Xd::Zero(3, num_pairs(model.num_uavs))),
      pair_scalar(Eigen::MatrixXd::Zero(num_pairs(model.num_uavs), 8)),
      tilt_max_key(Eigen::VectorXd::Constant(model.num_uavs, kNaN)),
      tan_tilt_max(Eigen::VectorXd::Zero(model.num_uavs)) {
  const Allocation alloc(model.r_i);
  P = alloc.P;
  PPt = alloc.P * alloc.P.transpose();
  rank_P = alloc.rank;
  // Eq. (35): P^T (P P^T)^{-1}, constant because r_i is; computed once here.
  P_pinv = rank_P == 6 ? min_norm_pseudo_inverse(alloc)
                       : Eigen::MatrixXd::Zero(3 * model.num_uavs, 6);
}

namespace {

// Why (params, model, ref, meas, estimates, ws, out) cannot be stepped, or nullptr. Static
// messages (out.failure is a static string); each names what to call to size the input.
const char* size_error(const ControllerParams& params, const ControllerModel& model,
                       const ReferenceSample& ref, const Measurement& meas,
                       const Eigen::VectorXd& estimates, const ControllerWorkspace& ws,
                       const ControllerOutput& out) {
  const int N = model.num_uavs;
  const auto n = static_cast<std::size_t>(N);
  const bool corrected = params.variant == ControllerVariant::kCorrected;
  for (const auto& k : kVectorGains)
    if ((params.*(k.member)).size() != n)
      return "a per-vehicle gain is not sized N: call resolve_controller_params first";
  for (const auto& k : kVectorEstimates)
    if ((params.*(k.member)).size() != n)
      return "a per-vehicle initial estimate is not sized N: call resolve_controller_params first";
  if (corrected)
    for (const auto& k : kVectorCorrected)
      if ((params.*(k.member)).size() != n)
        return "a per-vehicle corrected-design setting is not sized N: call "
               "resolve_controller_params first";
  if (model.m_i.size() != N || model.l_i.size() != N || model.F_Mi.size() != N ||
      model.r_i.cols() != N)
    return "the known model's per-vehicle vectors are not sized num_uavs";
  if (ws.num_uavs != N) return "the workspace was made for another team: ControllerWorkspace(model)";
  if (meas.p_i.cols() != N || meas.v_i.cols() != N || meas.Theta_i.cols() != N ||
      meas.w_i.cols() != N || meas.n_i.cols() != N)
    return "the measurement is not sized for the team: Measurement(N)";
  if (static_cast<int>(ref.p_di.size()) != N || static_cast<int>(ref.e_di.size()) != N ||
      static_cast<int>(ref.psi_di.size()) != N || static_cast<int>(ref.T_ref.size()) != N)
    return "the reference sample is not sized for the team: ReferenceGenerator::make_sample()";
  const int count = estimate_count(params, N);
  if (estimates.size() != count)
    return corrected ? "the estimate vector is not the corrected layout: size it with "
                       "estimate_count(params, N) (initial_estimates(params, model, meas0))"
                     : "the estimate vector is not the printed layout est::size(N)";
  if (out.num_uavs() != N || out.estimate_dot.size() != count)
    return "the output is not sized for this variant: ControllerOutput(params, N)";
  return nullptr;
}

}  // namespace

void controller_step(const ControllerParams& params, const ControllerModel& model,
                     const ReferenceSample& ref, const Measurement& meas,
                     const Eigen::VectorXd& estimates, ControllerWorkspace& ws,
                     ControllerOutput& out) {
  if (const char* why = size_error(params, model, ref, meas, estimates, ws, out)) {
    out.ok = false;
    out.failure = why;
    out.failure_code = StatusCode::kSizeMismatch;
    return;
  }
  switch (params.variant) {
    case ControllerVariant::kPrinted:
      printed_step(params, model, ref, meas, estimates, ws, out);
      return;
    case ControllerVariant::kCorrected:
      corrected_step(params, model, ref, meas, estimates, ws, out);
      return;
  }
}

}  // namespace cotrans
