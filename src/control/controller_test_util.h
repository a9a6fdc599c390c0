#pragma once
// Test helpers for the controller tests (not part of the library): analytic references
// with exact derivatives to kRefOrder, and trajectories of the measured state, so that
// exact derivatives can be compared with finite differences along time.
#include <cmath>
#include <random>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "cotrans/control/controller.h"
#include "cotrans/reference.h"
#include "testing/section_v.h"

namespace cotrans::testing {

/// x(t) = c + b t + A sin(w t + phi) per component; k-th derivative exactly.
struct SinePath {
  Vec3 c = Vec3::Zero(), b = Vec3::Zero(), A = Vec3::Zero(), w = Vec3::Ones(),
       phi = Vec3::Zero();
  Vec3 derivative(double t, int k) const {
    Vec3 r;
    for (int a = 0; a < 3; ++a) {
      const double s = A[a] * std::pow(w[a], k) * std::sin(w[a] * t + phi[a] + k * M_PI / 2);
      r[a] = s + (k == 0 ? c[a] + b[a] * t : (k == 1 ? b[a] : 0.0));
    }
    return r;
  }
  RefJet3 jet(double t) const {
    RefJet3 J;
    for (int k = 0; k <= kRefOrder; ++k) J.col(k) = derivative(t, k);
    return J;
  }
};

/// Omega(t) = (s - e) exp(-r t) + e with derivatives.
inline RefJet1 omega_jet(double s, double e, double r, double t) {
  RefJet1 J;
  for (int k = 0; k <= kRefOrder; ++k)
    J(k) = (s - e) * std::pow(-r, k) * std::exp(-r * t) + (k == 0 ? e : 0.0);
  return J;
}

/// A team, its references and a measured trajectory, all analytic in t.
struct Scenario {
  int N = 4;
  ControllerModel model;
  SinePath p_dL, Theta_dL;
  std::vector<SinePath> p_di;   // desired UAV positions
  std::vector<SinePath> psi_di;  // yaw references (x component used)
  // Omega families: start, end, rate.
  Vec3 OmL{7.8, 0.2, 0.4}, OmI{7.8, 0.2, 0.4}, OmH{2.0, 0.1, 0.1}, OmW{1.8, 0.1, 0.15};
  // Measured trajectory: p(t) = p0 + v0 t + a0 t^2 / 2 + j0 t^3 / 6.
  struct Poly {
    Vec3 p0 = Vec3::Zero(), v0 = Vec3::Zero(), a0 = Vec3::Zero(), j0 = Vec3::Zero();
    Vec3 v_bias = Vec3::Zero();  ///< added to the measured velocity only (tests that fail)
    Vec3 p(double t) const { return p0 + v0 * t + a0 * (t * t / 2) + j0 * (t * t * t / 6); }
    Vec3 v(double t) const { return v0 + a0 * t + j0 * (t * t / 2) + v_bias; }
  };
  Poly L;
  std::vector<Poly> uav;
  Vec3 Theta_L = Vec3::Zero(), w_L = Vec3::Zero();
  std::vector<Vec3> Theta_i, w_i;

  void fill(double t, ReferenceSample& ref, Measurement& m) const {
    ref.t = t;
    ref.p_dL = p_dL.jet(t);
    ref.Theta_dL = Theta_dL.jet(t);
    for (int i = 0; i < N; ++i) {
      ref.p_di[i] = p_di[i].jet(t);
      const RefJet3 y = psi_di[i].jet(t);
      ref.psi_di[i] = y.row(0);
      ref.e_di[i].setZero();
      ref.e_di[i](2, 0) = 1.0;
    }
    ref.Omega_dHL = omega_jet(OmL[0], OmL[1], OmL[2], t);
    ref.Omega_dHi = omega_jet(OmI[0], OmI[1], OmI[2], t);
    ref.Omega_Hij = omega_jet(OmH[0], OmH[1], OmH[2], t);
    ref.Omega_Wij = omega_jet(OmW[0], OmW[1], OmW[2], t);
    m.t = t;
    m.p_L = L.p(t);
    m.v_L = L.v(t);
    m.Theta_L = Theta_L;
    m.w_L = w_L;
    const Mat3 R_L = rotation_zyx(Theta_L);
    for (int i = 0; i < N; ++i) {
      m.p_i.col(i) = uav[i].p(t);
      m.v_i.col(i) = uav[i].v(t);
      m.Theta_i.col(i) = Theta_i[i];
      m.w_i.col(i) = w_i[i];
      const Vec3 a = m.p_L + R_L * model.r_i.col(i) - m.p_i.col(i);
      m.n_i.col(i) = a.normalized();
    }
  }
};

/// Section V's team (N = 4) with a random, smooth, constraint-respecting state near t0.
inline Scenario random_scenario(std::mt19937& rng, double err_scale = 0.3) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  auto rv = [&](double s) { return Vec3(s * U(rng), s * U(rng), s * U(rng)); };
  Scenario sc;
  const int N = sc.N;
  ControllerModel& c = sc.model;
  c.num_uavs = N;
  c.g = 9.81;
  c.m_L = 2.0;
  c.m_i = Eigen::VectorXd::Constant(N, 1.0);
  c.l_i = Eigen::VectorXd::Constant(N, 2.5);
  c.F_Mi = Eigen::VectorXd::Constant(N, 75.0);
  c.r_i = section_v_r_i();
  c.rotor_arm = Eigen::VectorXd::Constant(N, 0.2);
  c.rotor_thrust_factor = Eigen::VectorXd::Constant(N, 1e-5);
  c.rotor_drag_factor = Eigen::VectorXd::Constant(N, 1e-7);
  sc.p_dL.c = Vec3(-0.35, 0.0, -1.5) + rv(0.5);
  sc.p_dL.b = Vec3(0.2, 0.0, -0.2) + rv(0.2);
  sc.p_dL.A = Vec3(0.3, 3.5, 0.01) + rv(0.1);
  sc.p_dL.w = Vec3(0.7, 0.15, 2.5) + rv(0.05);
  sc.p_dL.phi = rv(1.0);
  sc.Theta_dL.A = rv(0.2);
  sc.Theta_dL.w = Vec3(0.5, 0.7, 0.3) + rv(0.1);
  sc.Theta_dL.phi = rv(1.0);
  sc.L.p0 = sc.p_dL.derivative(0.0, 0) + rv(err_scale * 3);
  sc.L.v0 = rv(1.0);
  sc.L.a0 = rv(1.0);
  sc.L.j0 = rv(1.0);
  sc.Theta_L = rv(0.3);
  sc.w_L = rv(0.5);
  // Formation: UAVs around the payload reference, about 2.4 m apart.
  const Vec3 offsets[4] = {{1.2, -1.2, -2.3}, {-1.2, -1.2, -2.4}, {-1.2, 1.2, -2.3},
                           {1.2, 1.2, -2.4}};
  for (int i = 0; i < N; ++i) {
    SinePath pd = sc.p_dL;
    pd.c += offsets[i] + rv(0.2);
    pd.A += rv(0.1);
    sc.p_di.push_back(pd);
    SinePath y;
    y.A = rv(0.3);
    y.phi = rv(1.0);
    sc.psi_di.push_back(y);
    Scenario::Poly q;
    q.p0 = pd.derivative(0.0, 0) + rv(err_scale);
    q.v0 = rv(1.0);
    q.a0 = rv(1.0);
    q.j0 = rv(1.0);
    sc.uav.push_back(q);
    sc.Theta_i.push_back(rv(0.3));
    sc.w_i.push_back(rv(0.5));
  }
  return sc;
}

/// Every switch of Corrections, C1 ... C15 in order.
inline constexpr bool Corrections::*kEveryCorrection[] = {
    &Corrections::certainty_equivalence_thrust,  &Corrections::weighted_barrier_cross_terms,
    &Corrections::projected_mass_estimate,       &Corrections::superposed_kinematic_laws,
    &Corrections::formation_tensions,            &Corrections::attitude_command_filter,
    &Corrections::speed_caps,                    &Corrections::certainty_equivalence_payload_torque,
    &Corrections::swing_damping,                 &Corrections::composite_inertia_adaptation,
    &Corrections::filtered_path_feedforward,     &Corrections::steady_force_estimates,
    &Corrections::funnel_projection,             &Corrections::leaning_formation,
    &Corrections::swing_washout};

/// The printed variant's parameters `printed` run as the corrected variant: the same value
/// of every key the two share, and the corrected design's own settings (which the printed
/// variant does not have) at their defaults. Every correction on.
inline ControllerParams printed_gains_in_corrected(const ControllerParams& printed, int N) {
  ControllerParams p = default_params(ControllerVariant::kCorrected, N);
  for_each_controller_param(printed, [&](std::string_view key, const std::vector<double>& v) {
    set_controller_param(p, key, v, N, nullptr);
  });
  return p;
}

}  // namespace cotrans::testing
