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

using ScalarMember = double ControllerParams::*;
using VectorMember = std::vector<double> ControllerParams::*;

struct ScalarKey {
  std::string_view key;
  ScalarMember member;
  bool positive;  ///< Section IV requires > 0
};
struct VectorKey {
  std::string_view key;
  VectorMember member;
  bool positive;
};

// Order: payload gains, per-vehicle gains, initial estimates, deadlock settings.
constexpr ScalarKey kScalarGains[] = {
    {"K_1L", &ControllerParams::K_1L, true},
    {"K_2L", &ControllerParams::K_2L, true},
    {"K_3L", &ControllerParams::K_3L, true},
    {"K_4L", &ControllerParams::K_4L, true},
    {"eps_L", &ControllerParams::eps_L, true},
    {"n_delta1L", &ControllerParams::n_delta1L, true},
    {"sigma_delta1L", &ControllerParams::sigma_delta1L, true},
    {"n_rhoJL", &ControllerParams::n_rhoJL, true},
    {"sigma_rhoJL", &ControllerParams::sigma_rhoJL, true},
    {"n_zetaL", &ControllerParams::n_zetaL, true},
    {"sigma_zetaL", &ControllerParams::sigma_zetaL, true},
    {"n_delta2L", &ControllerParams::n_delta2L, true},
    {"sigma_delta2L", &ControllerParams::sigma_delta2L, true},
};
constexpr VectorKey kVectorGains[] = {
    {"K_ei", &ControllerParams::K_ei, true},
    {"K_eij", &ControllerParams::K_eij, true},
    {"K_2i", &ControllerParams::K_2i, true},
    {"K_3i", &ControllerParams::K_3i, true},
    {"K_4i", &ControllerParams::K_4i, true},
    {"nu_i", &ControllerParams::nu_i, true},
    {"eps_i", &ControllerParams::eps_i, true},
    {"n_deltai", &ControllerParams::n_deltai, true},
    {"sigma_deltai", &ControllerParams::sigma_deltai, true},
    {"n_rhomi", &ControllerParams::n_rhomi, true},
    {"sigma_rhomi", &ControllerParams::sigma_rhomi, true},
    {"n_rhoJi", &ControllerParams::n_rhoJi, true},
    {"sigma_rhoJi", &ControllerParams::sigma_rhoJi, true},
    {"n_zetai", &ControllerParams::n_zetai, true},
    {"sigma_zetai", &ControllerParams::sigma_zetai, true},
};
// The corrected variant's own settings (docs/paper-notes.md, "Corrected design").
constexpr ScalarKey kScalarCorrected[] = {
    {"kappa_L", &ControllerParams::kappa_L, true},
    {"v_max_L", &ControllerParams::v_max_L, true},
    {"a_br_L", &ControllerParams::a_br_L, true},
    {"a_max_L", &ControllerParams::a_max_L, true},
    {"rho_JL_min", &ControllerParams::rho_JL_min, true},
    {"rho_JL_max", &ControllerParams::rho_JL_max, true},
    {"omega_ffL", &ControllerParams::omega_ffL, true},
    {"omega_IL", &ControllerParams::omega_IL, true},
    {"barrier_margin", &ControllerParams::barrier_margin, true},
    {"omega_lean", &ControllerParams::omega_lean, true},
};
constexpr VectorKey kVectorCorrected[] = {
    {"kappa_i", &ControllerParams::kappa_i, true},
    {"v_max_i", &ControllerParams::v_max_i, true},
    {"a_br_i", &ControllerParams::a_br_i, true},
    {"a_max_i", &ControllerParams::a_max_i, true},
    {"rho_mi_max_ratio", &ControllerParams::rho_mi_max_ratio, true},
    {"tilt_max_i", &ControllerParams::tilt_max_i, true},
    {"u_min_i", &ControllerParams::u_min_i, true},
    {"omega_fi", &ControllerParams::omega_fi, true},
    {"zeta_fi", &ControllerParams::zeta_fi, true},
    {"rho_Ji_min", &ControllerParams::rho_Ji_min, true},
    {"rho_Ji_max", &ControllerParams::rho_Ji_max, true},
    {"k_sw_i", &ControllerParams::k_sw_i, true},
    {"gamma_Ji", &ControllerParams::gamma_Ji, true},
    {"lambda_Ji", &ControllerParams::lambda_Ji, true},
    {"y0_Ji", &ControllerParams::y0_Ji, true},
    {"omega_Ii", &ControllerParams::omega_Ii, true},
};
/// Switches of the corrections, 1 = on, 0 = the printed equation.
constexpr ScalarKey kSwitches[] = {
    {"use_C1", &ControllerParams::use_C1, false}, {"use_C2", &ControllerParams::use_C2, false},
    {"use_C3", &ControllerParams::use_C3, false}, {"use_C4", &ControllerParams::use_C4, false},
    {"use_C5", &ControllerParams::use_C5, false}, {"use_C6", &ControllerParams::use_C6, false},
    {"use_C7", &ControllerParams::use_C7, false}, {"use_C8", &ControllerParams::use_C8, false},
    {"use_C9", &ControllerParams::use_C9, false}, {"use_C10", &ControllerParams::use_C10, false},
    {"use_C11", &ControllerParams::use_C11, false}, {"use_C12", &ControllerParams::use_C12, false},
    {"use_C13", &ControllerParams::use_C13, false}, {"use_C14", &ControllerParams::use_C14, false},
};
constexpr ScalarKey kScalarEstimates[] = {
    {"delta_hat_1L0", &ControllerParams::delta_hat_1L0, false},
    {"rho_hat_JL0", &ControllerParams::rho_hat_JL0, false},
    {"zeta_hat_L0", &ControllerParams::zeta_hat_L0, false},
    {"delta_hat_2L0", &ControllerParams::delta_hat_2L0, false},
};
constexpr VectorKey kVectorEstimates[] = {
    {"delta_hat_i0", &ControllerParams::delta_hat_i0, false},
    {"rho_hat_mi0", &ControllerParams::rho_hat_mi0, false},
    {"rho_hat_Ji0", &ControllerParams::rho_hat_Ji0, false},
    {"zeta_hat_i0", &ControllerParams::zeta_hat_i0, false},
};
constexpr ScalarKey kScalarDeadlock[] = {
    {"deadlock_threshold", &ControllerParams::deadlock_threshold, true},
    {"deadlock_bracket_tol", &ControllerParams::deadlock_bracket_tol, true},
};

void set_error(std::string* error, std::string msg) {
  if (error) *error = std::move(msg);
}

}  // namespace

ControllerParams default_params(ControllerVariant variant, int num_uavs) {
  // Section V's values; the corrected variant then changes the gains its corrections need
  // (docs/paper-notes.md, "Corrected design", with the reason for each).
  ControllerParams p;
  p.variant = variant;
  const auto n = static_cast<std::size_t>(num_uavs > 0 ? num_uavs : 0);
  p.K_ei.assign(n, 3.15);
  p.K_eij.assign(n, 0.45);
  p.K_2i.assign(n, 3.15);   // Section V's K_vi
  p.K_3i.assign(n, 0.75);   // Section V's K_Theta_i
  p.K_4i.assign(n, 1.2);    // Section V's K_omega_i
  p.nu_i.assign(n, 0.5);    // Section V's v_i
  p.eps_i.assign(n, 0.1);
  p.n_deltai.assign(n, 0.15);
  p.sigma_deltai.assign(n, 0.05);
  p.n_rhomi.assign(n, 0.1);
  p.sigma_rhomi.assign(n, 0.01);
  p.n_rhoJi.assign(n, 0.15);
  p.sigma_rhoJi.assign(n, 0.05);
  p.n_zetai.assign(n, 0.15);
  p.sigma_zetai.assign(n, 0.05);
  p.delta_hat_i0.assign(n, 0.0);
  p.rho_hat_mi0.assign(n, kNaN);  // m_i, filled from the known model
  p.rho_hat_Ji0.assign(n, 1.0);
  p.zeta_hat_i0.assign(n, 0.0);
  // Corrected-variant settings (ignored by the printed law).
  p.kappa_i.assign(n, 0.005);
  p.v_max_i.assign(n, 3.0);
  p.a_br_i.assign(n, 4.0);
  p.a_max_i.assign(n, 6.0);
  p.rho_mi_max_ratio.assign(n, 1.0 / (1.0 - std::tanh(1.0) * std::tanh(1.0)));
  p.tilt_max_i.assign(n, 1.0);
  p.u_min_i.assign(n, 0.2);
  p.omega_fi.assign(n, 40.0);
  p.zeta_fi.assign(n, 1.0);
  p.rho_Ji_min.assign(n, 0.005);
  p.rho_Ji_max.assign(n, 1.0);
  p.k_sw_i.assign(n, 0.5);
  p.gamma_Ji.assign(n, 5.0);
  p.lambda_Ji.assign(n, 20.0);
  p.y0_Ji.assign(n, 1.0);
  p.omega_Ii.assign(n, 1.0);
  if (variant == ControllerVariant::kCorrected) {
    p.K_1L = 1.0;
    p.K_2L = 6.0;
    p.K_3L = 2.35;
    p.K_4L = 4.0;
    p.K_ei.assign(n, 1.5);
    p.K_eij.assign(n, 1.0);
    p.K_2i.assign(n, 6.0);
    p.K_3i.assign(n, 12.0);
    p.K_4i.assign(n, 24.0);
    p.omega_ffL = 10.0;  // C11: above the position loops, below the attitude loop
    p.nu_i.assign(n, 0.5);  // unused while C6 is on
    p.n_rhomi.assign(n, kNaN);  // derived: 0.005 m_i (Section V's 0.005 at 1 kg)
    // Scale-free defaults (docs/paper-notes.md, "Scale-free defaults"): NaN = derived from
    // the team's physics by derive_corrected_defaults (Section V's team gives today's
    // numbers to within the rounding of the rules).
    p.rho_hat_Ji0.assign(n, kNaN);
    p.rho_Ji_min.assign(n, kNaN);
    p.rho_Ji_max.assign(n, kNaN);
    p.rho_hat_JL0 = kNaN;
    p.rho_JL_min = kNaN;
    p.rho_JL_max = kNaN;
    p.a_max_i.assign(n, kNaN);
    p.a_br_i.assign(n, kNaN);
    p.a_max_L = kNaN;
    p.a_br_L = kNaN;
    p.k_sw_i.assign(n, kNaN);
    p.n_rhoJi.assign(n, kNaN);
    p.n_rhoJL = kNaN;
    p.K_2L = kNaN;
    p.kappa_L = kNaN;
    p.n_delta1L = kNaN;
    p.omega_IL = kNaN;
    p.omega_Ii.assign(n, kNaN);
    p.omega_lean = kNaN;
  }
  return p;
}

void derive_corrected_defaults(ControllerParams& p, const ControllerModel& model) {
  const int N = model.num_uavs;
  if (N <= 0) return;
  const double g = model.g > 0.0 ? model.g : 9.81;
  auto mark = [&p](std::string_view key) {
    for (const std::string& k : p.derived)
      if (k == key) return;
    p.derived.emplace_back(key);
  };
  auto scalar = [&](double& v, std::string_view key, double value) {
    if (std::isnan(v)) {
      v = value;
      mark(key);
    }
  };
  auto vector = [&](std::vector<double>& v, std::string_view key, auto value_of) {
    if (v.size() == 1) v.assign(static_cast<std::size_t>(N), v[0]);
    if (static_cast<int>(v.size()) != N) return;  // reported by resolve_controller_params
    bool any = false;
    for (int i = 0; i < N; ++i)
      if (std::isnan(v[static_cast<std::size_t>(i)])) {
        v[static_cast<std::size_t>(i)] = value_of(i);
        any = true;
      }
    if (any) mark(key);
  };
  constexpr double kPriorRange = 30.0;  // projection interval [prior / 30, 30 prior]
  // UAV inertia prior: a quadrotor's roll/pitch inertia ~ m a^2 / 3 with its arm a; without
  // the arm, Section V's prior scaled as a body of the same density (J ~ m^(5/3)).
  auto J_i_prior = [&](int i) {
    const double m = model.m_i[i];
    const double a = model.rotor_arm.size() == N ? model.rotor_arm[i] : 0.0;
    return a > 0.0 ? m * a * a / 3.0 : 0.05 * std::pow(m, 5.0 / 3.0);
  };
  vector(p.rho_hat_Ji0, "rho_hat_Ji0", J_i_prior);
  vector(p.rho_Ji_min, "rho_Ji_min",
         [&](int i) { return p.rho_hat_Ji0[static_cast<std::size_t>(i)] / kPriorRange; });
  vector(p.rho_Ji_max, "rho_Ji_max",
         [&](int i) { return p.rho_hat_Ji0[static_cast<std::size_t>(i)] * kPriorRange; });
  // Payload inertia prior: the shape's solid when known, else a uniform solid whose
  // surface carries the attachment points (box: J_zz = m rho^2 / 3 at corner radius rho).
  double J_L = 0.0;
  if (model.J_L_prior.allFinite() && model.J_L_prior.trace() > 0.0) {
    J_L = model.J_L_prior.trace() / 3.0;
  } else {
    const Vec3 c = model.r_i.rowwise().mean();
    J_L = model.m_L * (model.r_i.colwise() - c).colwise().squaredNorm().mean() / 3.0;
  }
  if (!(J_L > 0.0)) J_L = 0.1 * model.m_L;
  scalar(p.rho_hat_JL0, "rho_hat_JL0", J_L);
  scalar(p.rho_JL_min, "rho_JL_min", p.rho_hat_JL0 / kPriorRange);
  scalar(p.rho_JL_max, "rho_JL_max", p.rho_hat_JL0 * kPriorRange);
  // Gradient gains of C6 / C8 (rho_dot = -n s^T a_r, units kg m^2 s^2): proportional to the
  // prior, so that the relative rate rho_dot / rho is the same for any scale (Section V's
  // former n_rhoJi = 0.15 at the prior 0.05, n_rhoJL = 0.25 at 0.5).
  // The vehicles' gradient gain is a tenth of that (0.3 prior, Section V 0.015): with the
  // sensing 10 ms late and a 5 m/s wind, the gradient law at 3 prior carried an estimate
  // from 0.09 to 0.97 kg m^2 within 0.7 s (the bursting of a gradient law under a delay it
  // does not model) and the attitude loop diverged; C10's prediction-error term moves the
  // estimate towards the truth at a scale-free rate, so the gradient's speed is not needed.
  vector(p.n_rhoJi, "n_rhoJi",
         [&](int i) { return 0.3 * p.rho_hat_Ji0[static_cast<std::size_t>(i)]; });
  // The payload's gradient law has no regressor to correct it (the tensions are not
  // measured): on Section V's payload with J_L x 0.1 it carried a correct prior 0.02 to its
  // bound 0.6 within 4 s (and the yaw loop into oscillation), so it is kept slow: the
  // estimate stays near the prior from the team's geometry.
  scalar(p.n_rhoJL, "n_rhoJL", 0.01 * p.rho_hat_JL0);
  // Acceleration caps from the thrust margin: a vehicle carrying its share m_L / N of the
  // payload has F_Mi / (m_i + m_L / N) - g to accelerate with.
  auto margin_i = [&](int i) {
    const double m = model.m_i[i] + model.m_L / N;
    return std::max(model.F_Mi[i] / m - g, 0.05 * g);
  };
  vector(p.a_max_i, "a_max_i", [&](int i) { return std::min(6.0, 0.3 * margin_i(i)); });
  vector(p.a_br_i, "a_br_i", [&](int i) { return std::min(4.0, 0.2 * margin_i(i)); });
  const double team_mass = model.m_L + model.m_i.sum();
  const double margin_L = std::max(model.F_Mi.sum() / team_mass - g, 0.05 * g);
  scalar(p.a_max_L, "a_max_L", std::min(4.0, 0.2 * margin_L));
  scalar(p.a_br_L, "a_br_L", std::min(4.0, 0.2 * margin_L));
  // The payload's translational loop (21) is written in forces: its gains are masses per
  // time (K_2L z_2L, kappa_L eta deta/dd E_L, the bound delta_hat_1L in N), so they scale
  // with m_L (Section V's 6, 0.02, 0.25 at m_L = 2 kg): the loop's rate K_2L / m_L = 3 1/s
  // for any payload. (Fixed, a 55 g payload's loop ran at 110 1/s, faster than the UAVs that
  // must deliver its forces, and its cables went slack.)
  // C3's rho_hat_mi (a mass) adapts at rho_dot = n z_2^T u_bar: n in kg s^2 / m^2, so n
  // scales with m_i for the same relative rate.
  vector(p.n_rhomi, "n_rhomi", [&](int i) { return 0.005 * model.m_i[i]; });
  scalar(p.K_2L, "K_2L", 3.0 * model.m_L);
  scalar(p.kappa_L, "kappa_L", 0.01 * model.m_L);
  scalar(p.n_delta1L, "n_delta1L", 0.125 * model.m_L);
  // C12: each steady-force estimate integrates its loop's velocity feedback at a sixth of
  // that loop's rate (K_2L / m_L for the payload, K_2i for a vehicle), so the integral
  // action settles a steady force well inside the loop's bandwidth without a resonance.
  scalar(p.omega_IL, "omega_IL", p.K_2L / model.m_L / 6.0);
  vector(p.omega_Ii, "omega_Ii", [&](int i) {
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
    scalar(p.omega_lean, "omega_lean", 0.5 * std::sqrt(g / model.l_i.maxCoeff()));
  // Swing damping: zeta = k_sw sqrt(g / l) / 2 = 1/2.
  vector(p.k_sw_i, "k_sw_i", [&](int i) { return std::sqrt(model.l_i[i] / g); });
}

bool set_controller_param(ControllerParams& params, std::string_view key,
                          const std::vector<double>& values, int num_uavs,
                          std::string* error) {
  auto scalar = [&](const ScalarKey& k) {
    if (values.size() != 1) {
      set_error(error, std::string(key) + ": expects one value, got " +
                           std::to_string(values.size()));
      return false;
    }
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
  for (const auto& k : kScalarGains)
    if (k.key == key) return scalar(k);
  for (const auto& k : kScalarEstimates)
    if (k.key == key) return scalar(k);
  for (const auto& k : kScalarDeadlock)
    if (k.key == key) return scalar(k);
  for (const auto& k : kScalarCorrected)
    if (k.key == key) return scalar(k);
  for (const auto& k : kSwitches)
    if (k.key == key) return scalar(k);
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
    for (const auto& k : kSwitches) visit(k.key, {params.*(k.member)});
    for (const auto& k : kScalarCorrected) visit(k.key, {params.*(k.member)});
    for (const auto& k : kVectorCorrected) visit(k.key, params.*(k.member));
  }
}

bool resolve_controller_params(ControllerParams& params, const ControllerModel& model,
                               std::string* error) {
  const int N = model.num_uavs;
  if (params.variant == ControllerVariant::kCorrected) derive_corrected_defaults(params, model);
  for (const auto& k : kScalarGains) {
    const double v = params.*(k.member);
    if (!std::isfinite(v) || (k.positive && !(v > 0.0))) {
      set_error(error, std::string(k.key) + " must be finite and > 0");
      return false;
    }
  }
  for (const auto& k : kScalarDeadlock) {
    const double v = params.*(k.member);
    if (!std::isfinite(v) || !(v > 0.0)) {
      set_error(error, std::string(k.key) + " must be finite and > 0");
      return false;
    }
  }
  const bool corrected = params.variant == ControllerVariant::kCorrected;
  for (const auto& k : kScalarCorrected) {
    if (!corrected) break;
    const double v = params.*(k.member);
    if (!std::isfinite(v) || !(v > 0.0)) {
      set_error(error, std::string(k.key) + " must be finite and > 0");
      return false;
    }
  }
  for (const auto& k : kSwitches) {
    if (!corrected) break;
    const double v = params.*(k.member);
    if (v != 0.0 && v != 1.0) {
      set_error(error, std::string(k.key) + " must be 0 (off) or 1 (on)");
      return false;
    }
  }
  if (corrected && !(params.barrier_margin < 0.5)) {
    set_error(error, "barrier_margin must be below 0.5 (a fraction of each funnel's width)");
    return false;
  }
  if (corrected && !(params.rho_JL_min < params.rho_JL_max)) {
    set_error(error, "rho_JL_min must be below rho_JL_max");
    return false;
  }
  for (const auto& k : kScalarEstimates) {
    if (!std::isfinite(params.*(k.member))) {
      set_error(error, std::string(k.key) + " must be finite");
      return false;
    }
  }
  auto fix_vector = [&](const VectorKey& k, bool allow_nan) {
    auto& v = params.*(k.member);
    if (v.size() == 1) v.assign(static_cast<std::size_t>(N), v[0]);
    if (static_cast<int>(v.size()) != N) {
      set_error(error, std::string(k.key) + ": expects one value or " + std::to_string(N) +
                           ", has " + std::to_string(v.size()));
      return false;
    }
    for (double x : v) {
      if (allow_nan && std::isnan(x)) continue;
      if (!std::isfinite(x) || (k.positive && !(x > 0.0))) {
        set_error(error, std::string(k.key) + (k.positive ? " must be finite and > 0"
                                                          : " must be finite"));
        return false;
      }
    }
    return true;
  };
  for (const auto& k : kVectorGains)
    if (!fix_vector(k, false)) return false;
  for (const auto& k : kVectorEstimates)
    if (!fix_vector(k, k.member == &ControllerParams::rho_hat_mi0)) return false;
  for (int i = 0; i < N; ++i)
    if (std::isnan(params.rho_hat_mi0[i])) params.rho_hat_mi0[i] = model.m_i[i];
  if (!corrected) return true;
  for (const auto& k : kVectorCorrected)
    if (!fix_vector(k, false)) return false;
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
  }
  return names;
}

bool leans_formation(const ControllerParams& p) {
  return p.variant == ControllerVariant::kCorrected && p.use_C12 != 0.0 && p.use_C14 != 0.0;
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

ControllerOutput::ControllerOutput(int N, int estimate_count)
    : F(Eigen::VectorXd::Zero(N)),
      tau(Eigen::Matrix3Xd::Zero(3, N)),
      rotor_speed(Eigen::Matrix4Xd::Zero(4, N)),
      estimate_dot(Eigen::VectorXd::Zero(estimate_count < 0 ? est::size(N) : estimate_count)),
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
      f_sep(Eigen::Matrix3Xd::Zero(3, model.num_uavs)),
      f_sep_dot(Eigen::Matrix3Xd::Zero(3, model.num_uavs)),
      pair_n(Eigen::Matrix3Xd::Zero(3, num_pairs(model.num_uavs))),
      pair_n_dot(Eigen::Matrix3Xd::Zero(3, num_pairs(model.num_uavs))),
      pair_scalar(Eigen::MatrixXd::Zero(num_pairs(model.num_uavs), 8)),
      tilt_max_key(Eigen::VectorXd::Constant(model.num_uavs, kNaN)),
      tan_tilt_max(Eigen::VectorXd::Zero(model.num_uavs)) {
  const Allocation alloc(model.r_i);
  P = alloc.P;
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
    return "the output is not sized for this variant: ControllerOutput(N, "
           "estimate_count(params, N))";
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
