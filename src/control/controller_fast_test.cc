// The optimised controller_step (docs/benchmarks.md) against the straightforward evaluation it was
// optimised from (src/testing/controller_straightforward.h: the code of printed.cc and
// corrected.cc before the optimisation, frozen): every field of ControllerOutput, every
// entry of estimate_dot, equal to 1e-12 relative, at random states away from the bounds
// (Omega - d > 5 % of Omega for every barrier), random teams N = 3..9, both variants, the
// corrected design with every correction on, every correction off and random subsets,
// rotor-level output on and off. "Relative" is entry by entry for scalar fields, vehicle by
// vehicle (the column's inf-norm) for vector fields, and law by law over the team for
// estimate_dot (see estimate_error); also wrap_angle against the fmod form it replaces.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "cotrans/control/controller.h"
#include "testing/controller_straightforward.h"

namespace cotrans {
namespace {

constexpr double kRelTol = 1e-12;

namespace sf = testing::straightforward;

struct Rng {
  explicit Rng(unsigned seed) : gen(seed) {}
  double u(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(gen); }
  Vec3 v(double s) { return Vec3(u(-s, s), u(-s, s), u(-s, s)); }
  std::mt19937 gen;
};

/// |a - b| / |b| entry by entry (an entry that is exactly 0 in b must be 0 in a, to 1e-300).
template <class A, class B>
double entry_error(const A& a, const B& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return INFINITY;
  double worst = 0.0;
  for (Eigen::Index c = 0; c < b.cols(); ++c)
    for (Eigen::Index r = 0; r < b.rows(); ++r) {
      const double diff = std::abs(a(r, c) - b(r, c));
      const double scale = std::abs(b(r, c));
      if (!std::isfinite(diff)) return INFINITY;
      worst = std::max(worst, scale > 0.0 ? diff / scale : (diff > 1e-300 ? INFINITY : 0.0));
    }
  return worst;
}

/// Column by column: |a_c - b_c|_inf / |b_c|_inf (a vector field against its own magnitude).
template <class A, class B>
double column_error(const A& a, const B& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return INFINITY;
  double worst = 0.0;
  for (Eigen::Index c = 0; c < b.cols(); ++c) {
    const double diff = (a.col(c) - b.col(c)).cwiseAbs().maxCoeff();
    const double scale = b.col(c).cwiseAbs().maxCoeff();
    if (!std::isfinite(diff)) return INFINITY;
    worst = std::max(worst, scale > 0.0 ? diff / scale : (diff > 1e-300 ? INFINITY : 0.0));
  }
  return worst;
}

/// estimate_dot law by law: each entry against the largest magnitude of its own law over
/// the team (the N values of (43), of (44), ..., of each command-filter state; the payload
/// laws each alone). An entry that is a near-cancellation of its terms (a leak against a
/// gradient) is only defined to the rounding of those terms, in either evaluation.
double estimate_error(const Eigen::VectorXd& a, const Eigen::VectorXd& b, int N) {
  if (a.size() != b.size()) return INFINITY;
  double worst = 0.0;
  auto family = [&](const std::vector<int>& idx) -> double {
    double scale = 0.0, diff = 0.0;
    for (int k : idx) {
      scale = std::max(scale, std::abs(b[k]));
      diff = std::max(diff, std::abs(a[k] - b[k]));
    }
    if (!std::isfinite(diff)) return INFINITY;
    return scale > 0.0 ? diff / scale : (diff > 1e-300 ? INFINITY : 0.0);
  };
  for (int k = 0; k < est::kPayloadCount; ++k) worst = std::max(worst, family({k}));
  for (int k = 0; k < est::kPerUav; ++k) {
    std::vector<int> idx;
    for (int i = 0; i < N; ++i) idx.push_back(est::uav(i, k));
    worst = std::max(worst, family(idx));
  }
  if (b.size() == est::size_corrected(N)) {
    for (int k = 0; k < est::kFilterPerUav; ++k) {
      std::vector<int> idx;
      for (int i = 0; i < N; ++i) idx.push_back(est::filter(i, k, N));
      worst = std::max(worst, family(idx));
    }
  }
  return worst;
}

double scalar_error(double a, double b) {
  const Eigen::Matrix<double, 1, 1> A(a), B(b);
  return entry_error(A, B);
}

/// The largest relative difference over every field of two outputs; *where names it.
double output_error(const ControllerOutput& a, const ControllerOutput& b, std::string* where) {
  double worst = 0.0;
  auto check = [&](double e, const char* name) {
    if (e > worst || std::isnan(e)) {
      worst = std::isnan(e) ? INFINITY : e;
      *where = name;
    }
  };
  check(entry_error(a.F, b.F), "F");
  check(column_error(a.tau, b.tau), "tau");
  // Rotor speeds per vehicle (Remark 8's inverse is a difference of thrust and torque
  // terms: a slow rotor is a cancellation of them; the vehicle's 4 speeds as one vector).
  check(column_error(a.rotor_speed, b.rotor_speed), "rotor_speed");
  check(a.rotor_clamped == b.rotor_clamped ? 0.0 : INFINITY, "rotor_clamped");
  check(estimate_error(a.estimate_dot, b.estimate_dot, b.num_uavs()), "estimate_dot");
  check(a.ok == b.ok ? 0.0 : INFINITY, "ok");
  check(std::string(a.failure) == b.failure ? 0.0 : INFINITY, "failure");
  check(scalar_error(a.d_eL, b.d_eL), "d_eL");
  check(scalar_error(a.eta_eL, b.eta_eL), "eta_eL");
  check(entry_error(a.d_ei, b.d_ei), "d_ei");
  check(entry_error(a.eta_ei, b.eta_ei), "eta_ei");
  check(entry_error(a.d_eij, b.d_eij), "d_eij");
  check(entry_error(a.eta_eij, b.eta_eij), "eta_eij");
  check(entry_error(a.theta_ij, b.theta_ij), "theta_ij");
  check(entry_error(a.E_norm, b.E_norm), "E_norm");
  check(a.deadlock == b.deadlock ? 0.0 : INFINITY, "deadlock");
  check(a.deadlock_count == b.deadlock_count ? 0.0 : INFINITY, "deadlock_count");
  check(column_error(a.alpha_pL, b.alpha_pL), "alpha_pL");
  check(column_error(a.alpha_dot_pL, b.alpha_dot_pL), "alpha_dot_pL");
  check(column_error(a.z_2L, b.z_2L), "z_2L");
  check(column_error(a.F_dL, b.F_dL), "F_dL");
  check(column_error(a.z_3L, b.z_3L), "z_3L");
  check(column_error(a.z_4L, b.z_4L), "z_4L");
  check(column_error(a.M_dL, b.M_dL), "M_dL");
  check(scalar_error(a.Xi_L, b.Xi_L), "Xi_L");
  check(column_error(a.T_d, b.T_d), "T_d");
  check(entry_error(a.T_d_norm, b.T_d_norm), "T_d_norm");
  check(column_error(a.alpha_pi, b.alpha_pi), "alpha_pi");
  check(column_error(a.alpha_dot_pi, b.alpha_dot_pi), "alpha_dot_pi");
  check(column_error(a.z_2i, b.z_2i), "z_2i");
  check(column_error(a.u_i, b.u_i), "u_i");
  check(column_error(a.Theta_di, b.Theta_di), "Theta_di");
  check(column_error(a.z_3i, b.z_3i), "z_3i");
  check(column_error(a.z_4i, b.z_4i), "z_4i");
  check(entry_error(a.Xi_i, b.Xi_i), "Xi_i");
  check(column_error(a.Theta_ci, b.Theta_ci), "Theta_ci");
  return worst;
}

/// One random problem: team, gains, reference, measurement and estimates.
struct Problem {
  ControllerParams params;
  ControllerModel model;
  ReferenceSample ref;
  Measurement meas;
  Eigen::VectorXd est;
};

/// Switch sets of the corrected design: all on, all off, and random subsets.
enum class Switches { kAllOn, kAllOff, kRandom };

Problem random_problem(Rng& rng, int N, ControllerVariant variant, Switches sw,
                       bool rotor_level) {
  Problem pb{ControllerParams{}, ControllerModel{}, ReferenceSample(N), Measurement(N),
             Eigen::VectorXd{}};
  ControllerModel& m = pb.model;
  m.num_uavs = N;
  m.g = 9.81;
  m.m_L = rng.u(0.5, 3.0);
  m.m_i.resize(N);
  m.l_i.resize(N);
  m.F_Mi.resize(N);
  m.r_i.resize(3, N);
  m.rotor_level = rotor_level;
  m.rotor_arm.resize(N);
  m.rotor_thrust_factor.resize(N);
  m.rotor_drag_factor.resize(N);
  for (int i = 0; i < N; ++i) {
    m.m_i[i] = rng.u(0.5, 2.0);
    m.l_i[i] = rng.u(1.0, 3.0);
    m.F_Mi[i] = rng.u(40.0, 80.0);
    const double a = 2.0 * M_PI * i / N + rng.u(-0.2, 0.2);
    m.r_i.col(i) = Vec3(0.5 * std::cos(a), 0.4 * std::sin(a), rng.u(-0.3, 0.3));
    m.rotor_arm[i] = rng.u(0.15, 0.3);
    m.rotor_thrust_factor[i] = rng.u(0.5e-5, 2e-5);
    m.rotor_drag_factor[i] = rng.u(0.5e-7, 2e-7);
  }

  // Gains: the variant's defaults, each per-vehicle gain scaled per vehicle (so that the
  // pair terms see K_eij[i] != K_eij[j]).
  ControllerParams& p = pb.params;
  p = default_params(variant, N);
  for (auto* v : {&p.K_ei, &p.K_eij, &p.K_2i, &p.K_3i, &p.K_4i, &p.nu_i, &p.eps_i,
                  &p.n_deltai, &p.sigma_deltai, &p.n_rhomi, &p.sigma_rhomi, &p.n_rhoJi,
                  &p.sigma_rhoJi, &p.n_zetai, &p.sigma_zetai, &p.kappa_i, &p.v_max_i,
                  &p.a_br_i, &p.a_max_i, &p.tilt_max_i, &p.u_min_i, &p.omega_fi, &p.zeta_fi,
                  &p.k_sw_i})
    for (double& x : *v) x *= rng.u(0.8, 1.2);
  if (variant == ControllerVariant::kCorrected) {
    Corrections& c = p.corrections;
    bool* sws[] = {&c.certainty_equivalence_thrust, &c.weighted_barrier_cross_terms,
                   &c.projected_mass_estimate, &c.superposed_kinematic_laws,
                   &c.formation_tensions, &c.attitude_command_filter, &c.speed_caps,
                   &c.certainty_equivalence_payload_torque, &c.swing_damping};
    for (bool* s : sws)
      *s = sw == Switches::kAllOn ? true : sw == Switches::kAllOff ? false : rng.u(0, 1) < 0.5;
    c.composite_inertia_adaptation = false;  // the frozen step predates C10 (its law is C6's gradient with the leak)
    c.filtered_path_feedforward = false;  // and C11 (it feeds the reference's own path rates forward)
    c.steady_force_estimates = false;  // and C12 (no steady-force estimates)
    c.funnel_projection = false;  // and C13 (it fails outside a funnel)
  }
  std::string err;
  EXPECT_TRUE(resolve_controller_params(p, m, &err)) << err;

  // Reference: a payload path, an attitude (yaw anywhere), a ring of UAV positions.
  ReferenceSample& ref = pb.ref;
  ref.t = rng.u(0.0, 40.0);
  for (int k = 0; k <= kRefOrder; ++k) {
    ref.p_dL.col(k) = rng.v(k == 0 ? 2.0 : 1.0);
    ref.Theta_dL.col(k) = rng.v(k == 0 ? 0.3 : 0.5);
  }
  ref.Theta_dL(2, 0) = rng.u(-3.1, 3.1);
  const double radius = 1.2 + 0.25 * N;
  for (int i = 0; i < N; ++i) {
    const double a = 2.0 * M_PI * i / N + rng.u(-0.1, 0.1);
    for (int k = 0; k <= kRefOrder; ++k) {
      ref.p_di[i].col(k) = ref.p_dL.col(k) + rng.v(0.3);
      ref.e_di[i].col(k) = rng.v(0.2);
      ref.psi_di[i](k) = rng.u(-0.5, 0.5);
      ref.T_ref[i](k) = rng.u(-1.0, 1.0);
    }
    ref.p_di[i].col(0) += Vec3(radius * std::cos(a), radius * std::sin(a), -2.0);
    ref.e_di[i].col(0) = (ref.e_di[i].col(0) + Vec3(0.0, 0.0, 1.0)).normalized();
    ref.psi_di[i](0) = rng.u(-3.1, 3.1);
    ref.T_ref[i](0) = rng.u(3.0, 20.0);
  }

  // Measurement: near the reference, attitudes up to 0.4 rad in roll and pitch.
  Measurement& ms = pb.meas;
  ms.t = ref.t;
  ms.p_L = ref.p_dL.col(0) + rng.v(0.5);
  ms.v_L = rng.v(1.0);
  ms.Theta_L = Vec3(rng.u(-0.4, 0.4), rng.u(-0.4, 0.4), rng.u(-3.1, 3.1));
  ms.w_L = rng.v(0.8);
  const Mat3 R_L = rotation_zyx(ms.Theta_L);
  for (int i = 0; i < N; ++i) {
    ms.p_i.col(i) = ref.p_di[i].col(0) + rng.v(0.3);
    ms.v_i.col(i) = rng.v(1.0);
    ms.Theta_i.col(i) = Vec3(rng.u(-0.4, 0.4), rng.u(-0.4, 0.4), rng.u(-3.1, 3.1));
    ms.w_i.col(i) = rng.v(0.8);
    ms.n_i.col(i) = (ms.p_L + R_L * m.r_i.col(i) - ms.p_i.col(i)).normalized();
  }

  // Bounds: every barrier's d at 5-95 % of its Omega (away from the bounds: Omega - d is
  // at least 5 % of Omega), with random rates.
  auto bound = [&](RefJet1& jet, double d_max) {
    jet(0) = std::max(d_max, 1e-3) / rng.u(0.05, 0.95);
    for (int k = 1; k <= kRefOrder; ++k) jet(k) = rng.u(-0.5, 0.5) * jet(0);
  };
  bound(ref.Omega_dHL, (ms.p_L - ref.p_dL.col(0)).norm());
  double d_ei_max = 0.0, above = 0.0, below = 0.0;
  for (int i = 0; i < N; ++i) {
    d_ei_max = std::max(d_ei_max, (ms.p_i.col(i) - ref.p_di[i].col(0)).norm());
    for (int j = i + 1; j < N; ++j) {
      const double x = (ms.p_i.col(i) - ms.p_i.col(j)).norm() -
                       (ref.p_di[i].col(0) - ref.p_di[j].col(0)).norm();
      above = std::max(above, x);
      below = std::max(below, -x);
    }
  }
  bound(ref.Omega_dHi, d_ei_max);
  bound(ref.Omega_Hij, above);
  bound(ref.Omega_Wij, below);

  // Estimates inside their projection intervals; command filters near the attitudes.
  pb.est = initial_estimates(p, m, ms);
  Eigen::VectorXd& x = pb.est;
  x[est::kDelta1L] = rng.u(0.0, 2.0);
  x[est::kRhoJL] = rng.u(0.05, 2.0);
  x[est::kZetaL] = rng.u(0.0, 2.0);
  x[est::kDelta2L] = rng.u(0.0, 2.0);
  for (int i = 0; i < N; ++i) {
    x[est::uav(i, est::kDeltai)] = rng.u(0.0, 2.0);
    x[est::uav(i, est::kRhomi)] = m.m_i[i] * rng.u(1.02, 1.5);
    x[est::uav(i, est::kRhoJi)] = rng.u(0.01, 0.5);
    x[est::uav(i, est::kZetai)] = rng.u(0.0, 2.0);
    if (variant == ControllerVariant::kCorrected) {
      x[est::filter(i, est::kPhiF, N)] = ms.Theta_i(0, i) + rng.u(-0.1, 0.1);
      x[est::filter(i, est::kThetaF, N)] = ms.Theta_i(1, i) + rng.u(-0.1, 0.1);
      x[est::filter(i, est::kPhiDotF, N)] = rng.u(-1.0, 1.0);
      x[est::filter(i, est::kThetaDotF, N)] = rng.u(-1.0, 1.0);
    }
  }
  return pb;
}

struct Compared {
  double error = 0.0;
  std::string where;
  bool ok = false;
};

/// Both evaluations of one problem; `frozen_problem` may differ from `pb` (to show that
/// the comparison sees a difference).
Compared compare(const Problem& pb, const Problem& frozen_problem) {
  const int N = pb.model.num_uavs;
  const int n_est = estimate_count(pb.params, N);
  ControllerWorkspace ws_fast(pb.model), ws_ref(frozen_problem.model);
  ControllerOutput fast(N, n_est), ref(N, n_est);
  // Twice on the same workspace: a second step must not see the first one's scratch.
  controller_step(pb.params, pb.model, pb.ref, pb.meas, pb.est, ws_fast, fast);
  controller_step(pb.params, pb.model, pb.ref, pb.meas, pb.est, ws_fast, fast);
  sf::sf_controller_step(frozen_problem.params, frozen_problem.model, frozen_problem.ref,
                         frozen_problem.meas, frozen_problem.est, ws_ref, ref);
  Compared c;
  c.error = output_error(fast, ref, &c.where);
  c.ok = ref.ok;
  return c;
}

struct Sweep {
  ControllerVariant variant;
  Switches switches;
  const char* name;
};

void run_sweep(const Sweep& s, unsigned seed) {
  Rng rng(seed);
  double worst = 0.0;
  std::string worst_where;
  int cases = 0;
  for (int N = 3; N <= 9; ++N) {
    for (int rep = 0; rep < 12; ++rep) {
      const bool rotor_level = rep % 2 == 1;
      const Problem pb = random_problem(rng, N, s.variant, s.switches, rotor_level);
      const Compared c = compare(pb, pb);
      ++cases;
      EXPECT_TRUE(c.ok) << s.name << " N = " << N << " rep " << rep << ": the frozen step failed";
      EXPECT_LE(c.error, kRelTol) << s.name << " N = " << N << " rep " << rep << ": " << c.where;
      if (c.error > worst) {
        worst = c.error;
        worst_where = c.where;
      }
    }
  }
  std::printf("%s: %d cases, worst relative difference %.3g (%s)\n", s.name, cases, worst,
              worst_where.c_str());
}

// GIVEN random teams N = 3..9 (rotor-level output on every second one), random gains,
//       references, states away from every bound and estimates inside their intervals
// WHEN  the optimised controller_step and the frozen straightforward step evaluate them
// THEN  every field of the output and every estimate derivative agree to 1e-12 relative.
TEST(ControllerFast, PrintedMatchesStraightforward) {
  run_sweep({ControllerVariant::kPrinted, Switches::kAllOn, "printed"}, 11);
}

TEST(ControllerFast, CorrectedAllCorrectionsOnMatchesStraightforward) {
  run_sweep({ControllerVariant::kCorrected, Switches::kAllOn, "corrected, C1-C9 on"}, 12);
}

TEST(ControllerFast, CorrectedAllCorrectionsOffMatchesStraightforward) {
  run_sweep({ControllerVariant::kCorrected, Switches::kAllOff, "corrected, C1-C9 off"}, 13);
}

TEST(ControllerFast, CorrectedRandomCorrectionSubsetsMatchStraightforward) {
  run_sweep({ControllerVariant::kCorrected, Switches::kRandom, "corrected, random subsets"}, 14);
}

// GIVEN a random problem, and the same problem with one input changed by 1e-9 relative
//       (a UAV position, the payload attitude, a per-vehicle gain, an estimate)
// WHEN  the optimised step evaluates the original and the frozen step the changed one
// THEN  the comparison reports a difference above the tolerance (it can fail).
TEST(ControllerFast, ComparisonSeesASmallPerturbation) {
  for (ControllerVariant v : {ControllerVariant::kPrinted, ControllerVariant::kCorrected}) {
    Rng rng(21);
    const Problem pb = random_problem(rng, 5, v, Switches::kAllOn, true);
    ASSERT_LE(compare(pb, pb).error, kRelTol);
    std::vector<Problem> changed(4, pb);
    changed[0].meas.p_i(1, 2) *= 1.0 + 1e-9;
    changed[1].meas.Theta_L(0) *= 1.0 + 1e-9;
    changed[2].params.K_2i[3] *= 1.0 + 1e-9;
    changed[3].est[est::uav(1, est::kRhoJi)] *= 1.0 + 1e-9;
    for (std::size_t k = 0; k < changed.size(); ++k) {
      const Compared c = compare(pb, changed[k]);
      EXPECT_GT(c.error, kRelTol) << "perturbation " << k << " not seen";
    }
  }
}

// GIVEN one workspace used for a step with some gains, then for the same problem with the
//       parameter-only constants changed (tilt limits, filter bandwidths, pair gains)
// WHEN  the optimised step runs on the reused workspace
// THEN  it matches the frozen step with the new gains (no stale parameter cache).
TEST(ControllerFast, WorkspaceReusedWithChangedGainsGivesTheNewGainsResult) {
  Rng rng(31);
  Problem pb = random_problem(rng, 6, ControllerVariant::kCorrected, Switches::kAllOn, false);
  const int N = pb.model.num_uavs;
  const int n_est = estimate_count(pb.params, N);
  ControllerWorkspace ws(pb.model), ws_ref(pb.model);
  ControllerOutput fast(N, n_est), ref(N, n_est);
  controller_step(pb.params, pb.model, pb.ref, pb.meas, pb.est, ws, fast);
  for (int i = 0; i < N; ++i) {
    pb.params.tilt_max_i[i] *= 0.7;
    pb.params.omega_fi[i] *= 1.3;
    pb.params.K_eij[i] *= 1.5;
  }
  controller_step(pb.params, pb.model, pb.ref, pb.meas, pb.est, ws, fast);
  sf::sf_controller_step(pb.params, pb.model, pb.ref, pb.meas, pb.est, ws_ref, ref);
  std::string where;
  EXPECT_LE(output_error(fast, ref, &where), kRelTol) << where;
}

// GIVEN angles across (-4 pi, 4 pi) (with the edges +-pi, +-3 pi), and beyond
// WHEN  the library's wrap_angle (a fast path without fmod) and the frozen fmod form wrap
// THEN  the results are equal bit for bit.
TEST(ControllerFast, WrapAngleEqualsTheFmodForm) {
  Rng rng(41);
  std::vector<double> xs = {0.0, -0.0, M_PI, -M_PI, 3 * M_PI, -3 * M_PI, 2 * M_PI, -2 * M_PI,
                            std::nextafter(M_PI, 0.0), std::nextafter(-M_PI, 0.0),
                            std::nextafter(3 * M_PI, 10.0), std::nextafter(-3 * M_PI, -10.0),
                            100.0, -1e6, 4 * M_PI, -4 * M_PI};
  for (int k = 0; k < 20000; ++k) xs.push_back(rng.u(-4.2 * M_PI, 4.2 * M_PI));
  for (double x : xs) {
    const double a = wrap_angle(x), b = sf::sf_wrap_angle(x);
    EXPECT_TRUE(a == b && std::signbit(a) == std::signbit(b)) << x << ": " << a << " vs " << b;
  }
}

}  // namespace
}  // namespace cotrans
