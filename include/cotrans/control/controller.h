#pragma once
// The cooperative-transport controller of Section IV of the paper
// ("Adaptive Cooperative Load Transportation by a Team of Quadrotors With Multiple
// Constraint Requirements"): universal-barrier-function
// backstepping, cable tensions as virtual controls, the allocation (35), and the adaptive
// laws (22), (29)-(31), (43)-(44), (60)-(61).
//
//   (params, known model, reference at t, measurement, adaptive estimates)
//       => (thrusts F_i, torques tau_i, rotor speeds, estimate derivatives, diagnostics)
//
// A pure step: no heap allocation (the workspace and the output are sized once), no I/O.
// It sees only what a team measures (positions, attitudes, velocities, cable directions);
// the true inertias J_L, J_i and the tensions T_i stay inside the plant.
//
// Symbols keep the paper's names (K_1L, eta_eL, rho_hat_mi); Section V's K_vi, K_Theta_i,
// K_omega_i, v_i are Section IV's K_2i, K_3i, K_4i, nu_i and are stored under those names.
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "cotrans/reference.h"
#include "cotrans/rotation.h"
#include "cotrans/status.h"

namespace cotrans {

/// The value of a ControllerParams number that is not set (see ControllerParams).
inline constexpr double kNotSet = std::numeric_limits<double>::quiet_NaN();

enum class ControllerVariant {
  kPrinted,    ///< Section IV exactly as printed (docs/paper-notes.md)
  kCorrected,  ///< the corrected design (src/control/corrected.cc), the default
};

/// The corrections of the corrected design (docs/paper-notes.md, "Corrected design"; listed
/// with the equation each replaces in corrected.h), one switch each: true (the default) runs
/// the correction, false the printed equation it replaces (the ablation study). C17 is an
/// option, off by default (it trades wind for still air: docs/paper-notes.md, C17). The
/// scenario keys use_C1 ... use_C17 (values 1 = on, 0 = off) map onto them one to one; the
/// printed variant ignores them.
struct Corrections {
  bool certainty_equivalence_thrust = true;  ///< C1: certainty-equivalence thrust u_i = rho_hat_mi u_bar_i, u_i3 > 0, atan2
  bool weighted_barrier_cross_terms = true;  ///< C2: weighted barrier cross-terms kappa in (21), (42)
  bool projected_mass_estimate = true;       ///< C3: rho_hat_mi projected onto [m_i, rho_mi_max_ratio m_i]
  bool superposed_kinematic_laws = true;     ///< C4: full p_dot_di feedforward, per-barrier superposition for (38)
  bool formation_tensions = true;            ///< C5: tensions t_ref + P+ (w - P t_ref) (35), whole cable force fed forward (42)
  bool attitude_command_filter = true;       ///< C6: attitude command filter and certainty-equivalence torque (56)-(61)
  bool speed_caps = true;                    ///< C7: smooth speed and braking cap on the feedback of (18), (38)
  bool certainty_equivalence_payload_torque = true;  ///< C8: certainty-equivalence payload torque (27)-(31)
  bool swing_damping = true;                 ///< C9: swing damping from the measured cable directions in (38)
  bool composite_inertia_adaptation = true;  ///< C10: prediction-error adaptation of rho_hat_Ji, in place of C6's gradient
  bool filtered_path_feedforward = true;     ///< C11: path velocity and acceleration fed forward through a filter in (18), (21), (38), (42)
  bool steady_force_estimates = true;        ///< C12: adaptive steady-force estimates on payload and vehicles in (21), (42)
  bool funnel_projection = true;             ///< C13: measured errors outside a funnel projected onto its inner edge in (15)
  bool leaning_formation = true;             ///< C14: the balanced formation leans into C12's payload estimate (needs C12)
  bool swing_washout = true;                 ///< C15: C9 acts on the swing only: a steady cable lean washed out of (38) (needs C9)
  bool along_cable_allocation = true;        ///< C16: (35)'s correction of C5 asks each cable for force along its formation direction first (needs C5)
  bool swing_moves_slot = false;             ///< C17: C9's command moves the vehicle's tracked slot (a leaky state) instead of opposing its tracking law (needs C9)
};

/// Every gain of Section IV under its Section IV name. Per-vehicle gains are vectors of
/// size N (set_controller_param replicates a single value to all vehicles).
///
/// Defaults: default_params(variant, N) is the one place they are written (one table in
/// controller.cc, one row per key with its printed and its corrected default). A
/// default-constructed ControllerParams holds none: every number is NaN ("not set") and
/// every per-vehicle vector empty, so resolve_controller_params and Controller::create
/// refuse it with a message naming the first field not set. Why not in-class defaults: the
/// variants differ in a third of the keys and the corrected variant derives twenty more
/// from the team (NaN = derive, derive_corrected_defaults), so numbers written here would
/// be a third list, right for at most one variant, and `ControllerParams p;` would silently
/// run one variant's gains under the other's law. Likewise, a key the variant does not use
/// is NaN in its defaults (the printed variant's corrected-design settings): switching the
/// variant of a set of defaults is refused, naming the first such key.
struct ControllerParams {
  ControllerVariant variant = ControllerVariant::kCorrected;  ///< the default

  // --- payload, Steps 1-4 ---
  double K_1L = kNotSet;             ///< (18) position-kinematics gain
  double K_2L = kNotSet;             ///< (21) translational-dynamics gain
  double K_3L = kNotSet;             ///< (25) attitude-kinematics gain
  double K_4L = kNotSet;             ///< (28) attitude-dynamics gain
  double eps_L = kNotSet;            ///< varepsilon_L of (21), (22), (27), (28), (30), (31)
  double n_delta1L = kNotSet;        ///< (22)
  double sigma_delta1L = kNotSet;    ///< (22)
  double n_rhoJL = kNotSet;          ///< (29)
  double sigma_rhoJL = kNotSet;      ///< (29)
  double n_zetaL = kNotSet;          ///< (30)
  double sigma_zetaL = kNotSet;      ///< (30)
  double n_delta2L = kNotSet;        ///< (31)
  double sigma_delta2L = kNotSet;    ///< (31)

  // --- per UAV, Steps 6-9 (size N each) ---
  std::vector<double> K_ei;          ///< (38) own-tracking barrier gain
  std::vector<double> K_eij;         ///< (38) separation barrier gain; K_eij[i] is used
                                     ///<      for every pair (i, j) in vehicle i's bracket
  std::vector<double> K_2i;          ///< (42) = Section V's K_vi
  std::vector<double> K_3i;          ///< (56) = Section V's K_Theta_i
  std::vector<double> K_4i;          ///< (59) = Section V's K_omega_i
  std::vector<double> nu_i;          ///< (56) = Section V's v_i (not Remark 8's thrust factor)
  std::vector<double> eps_i;         ///< varepsilon_i of (41)-(43), (58), (59), (61)
  std::vector<double> n_deltai;      ///< (43)
  std::vector<double> sigma_deltai;  ///< (43)
  std::vector<double> n_rhomi;       ///< (44)
  std::vector<double> sigma_rhomi;   ///< (44)
  std::vector<double> n_rhoJi;       ///< (60)
  std::vector<double> sigma_rhoJi;   ///< (60)
  std::vector<double> n_zetai;       ///< (61)
  std::vector<double> sigma_zetai;   ///< (61)

  // --- initial adaptive estimates (not given by the paper; see docs/paper-notes.md) ---
  double delta_hat_1L0 = kNotSet;    ///< bound estimate: unknown, start at 0 (the sigma-leak's rest)
  double rho_hat_JL0 = kNotSet;      ///< estimate of 1/J_L: unknown, neutral scale 1
  double zeta_hat_L0 = kNotSet;      ///< bound estimate of ||J_L||^2: start at 0
  double delta_hat_2L0 = kNotSet;    ///< bound estimate: start at 0
  std::vector<double> delta_hat_i0;  ///< bound estimates: 0
  /// rho_mi = 1/underline(b)_mi >= m_i since b_mi <= 1/m_i: start at m_i.
  /// NaN (both variants' default) means "m_i of the known model" (resolve_controller_params fills it in).
  std::vector<double> rho_hat_mi0;
  std::vector<double> rho_hat_Ji0;   ///< estimate of 1/J_i: unknown, neutral scale 1
  std::vector<double> zeta_hat_i0;   ///< bound estimate: 0

  // --- corrected variant only (docs/paper-notes.md, "Corrected design") ---
  // The printed variant ignores all of these (its defaults leave them NaN: not used).
  Corrections corrections;  ///< which corrections run (keys use_C1 ... use_C14)
  double kappa_L = kNotSet;          ///< C2: weight of eta dEta/dd E_L in (21) [1]
  std::vector<double> kappa_i;       ///< C2: weight of E_i in (42) [1]
  double v_max_L = kNotSet;          ///< C7: cap of the feedback speed of (18) [m/s]
  double a_br_L = kNotSet;           ///< C7: braking deceleration of (18) [m/s^2]
  std::vector<double> v_max_i;       ///< C7: cap of the own-tracking feedback speed of (38) [m/s]
  std::vector<double> a_br_i;        ///< C7: braking deceleration of (38) [m/s^2]
  double a_max_L = kNotSet;          ///< C7: cap of the velocity feedback of (21) [m/s^2]
  std::vector<double> a_max_i;       ///< C7: cap of the velocity feedback of (42) [m/s^2]
  std::vector<double> rho_mi_max_ratio; ///< C3: 1/(1 - tanh^2 1), the (40) model's bound
  std::vector<double> tilt_max_i;    ///< C1: largest commanded tilt [rad]
  std::vector<double> u_min_i;       ///< C1: least u_i3 as a fraction of m_i g [1]
  std::vector<double> omega_fi;      ///< C6: command filter bandwidth [rad/s]
  std::vector<double> zeta_fi;       ///< C6: command filter damping ratio [1]
  double rho_JL_min = kNotSet;       ///< C8: projection interval of rho_hat_JL [kg m^2]
  double rho_JL_max = kNotSet;
  std::vector<double> rho_Ji_min;    ///< C6: projection interval of rho_hat_Ji [kg m^2]
  std::vector<double> rho_Ji_max;
  std::vector<double> k_sw_i;        ///< C9: swing-damping time constant [s]
  std::vector<double> gamma_Ji;      ///< C10: prediction-error adaptation rate [1/s]
  std::vector<double> lambda_Ji;     ///< C10: regressor filter bandwidth [rad/s]
  std::vector<double> y0_Ji;         ///< C10: excitation floor of the normalisation [rad/s^2]
  /// C11: the payload path's velocity and acceleration are fed forward (18), (21), (38), (42)
  /// through a critically damped second-order filter, so reference content faster than the
  /// team's loops is not turned into tension swings (the errors keep the true reference).
  double omega_ffL = kNotSet;        ///< C11: bandwidth of that filter [rad/s]
  /// C12: adaptive estimates of a steady force on the payload (in (21)) and on each vehicle
  /// (in (42)), such as a mean wind's drag, adapted by the velocity errors z_2L, z_2i and
  /// bounded by projection: the integral action the paper's bound estimates lack.
  double omega_IL = kNotSet;         ///< C12: payload estimate's rate, relative to K_2L [1/s]
  std::vector<double> omega_Ii;      ///< C12: vehicle estimate's rate, relative to K_2i [1/s]
  /// C13: a measured error outside a funnel (sensing noise) is projected onto the funnel's
  /// inner edge (1 - barrier_margin) Omega before the barriers see it, so the law stays
  /// defined; constraints are judged on the true state, never on this projection.
  double barrier_margin = kNotSet;   ///< C13: the projection's edge, a fraction of Omega [1]
  /// C14: the balanced formation leans into C12's payload estimate: the reference wrench of
  /// its allocation carries d_hat_L passed through a critically damped filter at
  /// omega_lean (formation_load()), so the cables, not a standing error, carry a steady
  /// force. Needs C12; the lookahead rule ignores it.
  double omega_lean = kNotSet;       ///< C14: bandwidth of that filter [rad/s]
  /// C15: C9's swing damping acts on n_i - e_di minus its own low-pass at omega_sw_i (a
  /// washout), so a steady difference (a cable held off its formation direction by a force
  /// the lean has not yet taken up) is not turned into a steady drift of the vehicle.
  std::vector<double> omega_sw_i;    ///< C15: corner of the washout [rad/s]
  std::vector<double> omega_slot_i;  ///< C17: leak of the slot offset back to the formation [1/s]
  /// C16: C5's correction P^+ (w - P t_ref) is allocated with a force across a cable's
  /// formation direction e_di costing beta_across times one along it, so the payload's
  /// feedback is carried by tension differences (delivered at once) rather than by forces
  /// across the cables (delivered only as the vehicles move). 1 is the minimum norm.
  double beta_across = kNotSet;      ///< C16: weight of across-cable force [1]

  /// Keys whose values resolve_controller_params derived from the known model (the
  /// corrected defaults that scale with the team: docs/paper-notes.md, "Scale-free
  /// defaults"); every other key is given (by the user or a fixed default). Not a key.
  std::vector<std::string> derived;

  // --- Remark 4 deadlock handling (not in the paper) ---
  /// ||E_i|| below which (38)'s 1/(E_i^T E_i) is replaced by 1/deadlock_threshold^2
  /// (a saturated inverse, continuous at the threshold) [units of E_i, ~m].
  double deadlock_threshold = kNotSet;
  /// The bracket of (38) counts as "not ~0" above this magnitude; ||E_i|| below the
  /// threshold with such a bracket is reported as a deadlock [m^2/s].
  double deadlock_bracket_tol = kNotSet;
};

/// Defaults of a variant, per-vehicle vectors sized num_uavs: Section V's values for the
/// printed law; the corrected variant changes the gains its corrections need
/// (docs/paper-notes.md, "Corrected design") and leaves NaN the ones it derives from the
/// team (derive_corrected_defaults). The one place defaults are written (see
/// ControllerParams); every correction is on.
ControllerParams default_params(ControllerVariant variant, int num_uavs);

/// Sets one numeric parameter by its Section IV key ("K_1L", "K_2i", "rho_hat_mi0", ...).
/// Payload keys take exactly one value; per-vehicle keys one value (all vehicles) or
/// num_uavs values. Unknown key or wrong count -> false and a message in *error.
/// (`variant` is not a numeric key: the io layer sets ControllerParams::variant.)
bool set_controller_param(ControllerParams& params, std::string_view key,
                          const std::vector<double>& values, int num_uavs,
                          std::string* error);

/// Visits every numeric parameter with its key, in a fixed documented order
/// (payload gains, per-vehicle gains, initial estimates, deadlock settings).
void for_each_controller_param(
    const ControllerParams& params,
    const std::function<void(std::string_view, const std::vector<double>&)>& visit);

/// What the team KNOWS (Assumption 3; known_parameters() in simulator_bridge.h fills it
/// from a simulator Model): masses, geometry, thrust limits, rotor constants.
/// Never the true inertias J_L, J_i.
struct ControllerModel {
  int num_uavs = 0;
  /// Prior of the payload inertia from what the team knows of its shape (payload.shape's
  /// uniform solid, payload frame); zero: unknown, the prior then comes from the attachment
  /// points (derive_corrected_defaults). Never the plant's J_L.
  Mat3 J_L_prior = Mat3::Zero();
  double g = 9.81;              ///< gravity along +z [m/s^2]
  double m_L = 0.0;             ///< payload mass [kg]
  Eigen::VectorXd m_i;          ///< UAV masses (N) [kg]
  Eigen::VectorXd l_i;          ///< cable lengths (N) [m]
  Eigen::VectorXd F_Mi;         ///< thrust limits (N) [N]
  Eigen::Matrix3Xd r_i;         ///< attachment points, payload frame (3 x N) [m]
  bool rotor_level = false;     ///< Remark 8 actuation: output rotor speeds
  Eigen::VectorXd rotor_arm;    ///< Remark 8's l_i (N) [m]
  Eigen::VectorXd rotor_thrust_factor;  ///< Remark 8's v_i (N) [N s^2]
  Eigen::VectorXd rotor_drag_factor;    ///< Remark 8's drag factor (N) [N m s^2]
};


/// The corrected variant's scale-free defaults (docs/paper-notes.md, "Scale-free
/// defaults"): each parameter left NaN is set from the team's physics and its key appended
/// to params.derived; a finite value (given) is kept. Called by resolve_controller_params.
///  - inertia priors: rho_hat_Ji0 = m_i a_i^2 / 3 with the rotor arm a_i when known, else
///    0.05 kg m^2 (m_i / 1 kg)^2 (Section V's prior, scaled as real vehicles' inertias
///    scale with their mass); rho_hat_JL0 = the isotropic part trace(J)/3 of J_L_prior when given, else
///    m_L mean_i |r_i - r_c|^2 / 3 (a uniform solid whose surface carries the attachment
///    points); projection intervals [prior / 30, 30 prior];
///  - acceleration caps from the thrust margin a_i = F_Mi / (m_i + m_L / N) - g:
///    a_max_i = min(6, 0.3 a_i), a_br_i = min(4, 0.2 a_i) [m/s^2]; the payload's from the
///    team's margin (sum F_Mi / (m_L + sum m_i) - g): a_max_L = min(4, 0.2 a), a_br_L the same;
///  - swing damping k_sw_i = sqrt(l_i / g) (damping ratio 1/2 of the pendulum sqrt(g / l_i)).
void derive_corrected_defaults(ControllerParams& params, const ControllerModel& model);
/// Fills the "from the model" defaults (NaN rho_hat_mi0 -> m_i; for the corrected variant
/// every NaN scale-free default from the team's physics, listed in params.derived: see
/// derive_corrected_defaults) and replicates size-1 per-vehicle vectors to size N. Returns false with a message if a vector has a wrong
/// size or a gain is not finite / not positive where the paper requires > 0.
bool resolve_controller_params(ControllerParams& params, const ControllerModel& model,
                               std::string* error);

/// What the team measures. Angular velocities are body-frame; n_i are world-frame unit
/// vectors from UAV i towards its attachment point (the paper's R(Theta_L) e_i).
struct Measurement {
  double t = 0.0;
  Vec3 p_L = Vec3::Zero(), v_L = Vec3::Zero();          ///< world [m], [m/s]
  Vec3 Theta_L = Vec3::Zero();                          ///< ZYX Euler (phi, theta, psi)
  Vec3 w_L = Vec3::Zero();                              ///< body [rad/s]
  Eigen::Matrix3Xd p_i, v_i, Theta_i, w_i;              ///< (3 x N) each
  Eigen::Matrix3Xd n_i;                                 ///< (3 x N) world, unit
  explicit Measurement(int num_uavs = 0);
};

/// Adaptive estimates, one vector of size 4 + 4 N:
///   [0] delta_hat_1L (22)  [1] rho_hat_JL (29)  [2] zeta_hat_L (30)  [3] delta_hat_2L (31)
///   then for UAV i (0-based) at 4 + 4 i + k:
///   k = 0 delta_hat_i (43), 1 rho_hat_mi (44), 2 rho_hat_Ji (60), 3 zeta_hat_i (61).
namespace est {
inline constexpr int kDelta1L = 0, kRhoJL = 1, kZetaL = 2, kDelta2L = 3;
inline constexpr int kPayloadCount = 4, kPerUav = 4;
inline constexpr int kDeltai = 0, kRhomi = 1, kRhoJi = 2, kZetai = 3;
inline constexpr int size(int num_uavs) { return kPayloadCount + kPerUav * num_uavs; }
inline constexpr int uav(int i, int k) { return kPayloadCount + kPerUav * i + k; }
/// The corrected variant appends, per UAV, the state of its attitude command filter
/// (docs/paper-notes.md, "Corrected design", C6) after the estimates above, at
/// size(N) + kFilterPerUav i + k: k = 0 phi_fi, 1 theta_fi, 2 phi_dot_fi, 3 theta_dot_fi,
/// then C10's regressor filters: k = 4..6 the low-passed body rate w_f (x, y, z), k = 7..9
/// the low-passed torque tau_f (x, y, z).
inline constexpr int kFilterPerUav = 10;
inline constexpr int kPhiF = 0, kThetaF = 1, kPhiDotF = 2, kThetaDotF = 3;
inline constexpr int kWf = 4, kTauf = 7;
inline constexpr int filter(int i, int k, int num_uavs) {
  return size(num_uavs) + kFilterPerUav * i + k;
}
/// Then C11's feedforward filter of the payload path velocity (docs/paper-notes.md, C11), at
/// feedforward(k): k = 0..2 the filtered velocity v_f (x, y, z), k = 3..5 its rate a_f.
inline constexpr int kFeedforwardCount = 6;
inline constexpr int kVf = 0, kAf = 3;
inline constexpr int feedforward(int k, int num_uavs) {
  return size(num_uavs) + kFilterPerUav * num_uavs + k;
}
/// Then C12's steady-force estimates (docs/paper-notes.md, C12): disturbance_L(a) the
/// payload's d_hat_L [N] (a = x, y, z), disturbance_i(i, a) vehicle i's d_hat_i [m/s^2].
inline constexpr int disturbance_L(int a, int num_uavs) {
  return size(num_uavs) + kFilterPerUav * num_uavs + kFeedforwardCount + a;
}
inline constexpr int disturbance_i(int i, int a, int num_uavs) {
  return disturbance_L(3, num_uavs) + 3 * i + a;
}
/// Then C14's filter of d_hat_L (docs/paper-notes.md, C14): lean(k), k = 0..2 the filtered
/// force f (x, y, z) [N], k = 3..5 its rate.
inline constexpr int kLeanF = 0, kLeanFDot = 3;
inline constexpr int lean(int k, int num_uavs) { return disturbance_i(num_uavs, 0, num_uavs) + k; }
/// Then C15's washout state (docs/paper-notes.md, C15): swing_mean(i, a) the low-passed
/// n_i - e_di of vehicle i (a = x, y, z; world frame, dimensionless).
inline constexpr int swing_mean(int i, int a, int num_uavs) { return lean(6, num_uavs) + 3 * i + a; }
/// Then C17's slot offsets: swing_slot(i, a) vehicle i's tracked slot less p_di.
inline constexpr int swing_slot(int i, int a, int num_uavs) { return swing_mean(num_uavs, 0, num_uavs) + 3 * i + a; }
inline constexpr int size_corrected(int num_uavs) { return swing_slot(num_uavs, 0, num_uavs); }
}  // namespace est
/// Names for logging, in layout order: delta_hat_1L, rho_hat_JL, zeta_hat_L, delta_hat_2L,
/// then per vehicle (1-based) delta_hat_1, rho_hat_m1, rho_hat_J1, zeta_hat_1, ...
std::vector<std::string> estimate_names(int num_uavs);
/// Names for the variant's whole estimate vector (the corrected variant adds phi_f1,
/// theta_f1, phi_dot_f1, theta_dot_f1, ... after the above).
std::vector<std::string> estimate_names(const ControllerParams& params, int num_uavs);
/// Length of the variant's estimate vector: est::size(N) printed, est::size_corrected(N).
int estimate_count(const ControllerParams& params, int num_uavs);
/// Initial estimates from params (NaN rho_hat_mi0 -> m_i), in the variant's layout
/// (estimate_count long); the corrected variant's command filters start level.
Eigen::VectorXd initial_estimates(const ControllerParams& params, const ControllerModel& model);
/// The variant's initial estimate vector (estimate_count long); the corrected variant's
/// attitude command filters start at the measured roll and pitch with zero rates.
Eigen::VectorXd initial_estimates(const ControllerParams& params, const ControllerModel& model,
                                  const Measurement& meas0);

/// C14: the steady load the balanced formation leans into at time t, from the estimates at
/// t (the filtered force f, its rate, and its acceleration from the filter's law); zero
/// for the printed variant or with C12 or C14 off. Pass it to ReferenceGenerator::sample.
FormationLoad formation_load(const ControllerParams& params, const Eigen::VectorXd& estimates,
                             int num_uavs, double t);
/// Whether formation_load() can be non-zero for these parameters.
bool leans_formation(const ControllerParams& params);

/// Index of pair (i, j), i < j, in the pair-ordered vectors: (0,1), (0,2), ..., (N-2,N-1).
inline constexpr int pair_index(int i, int j, int num_uavs) {
  return i * num_uavs - i * (i + 1) / 2 + (j - i - 1);
}
inline constexpr int num_pairs(int num_uavs) { return num_uavs * (num_uavs - 1) / 2; }

/// Everything a step produces. Sized once by the constructor.
struct ControllerOutput {
  // --- commands ---
  Eigen::VectorXd F;             ///< F_i = ||u_i|| (85), commanded, unsaturated (N) [N]
  Eigen::Matrix3Xd tau;          ///< tau_i (58), body frame (3 x N) [N m]
  Eigen::Matrix4Xd rotor_speed;  ///< Remark 8 inverse when rotor-level (4 x N) [rad/s]
  int rotor_clamped = 0;         ///< rotors whose speed^2 came out negative (set to 0)
  Eigen::VectorXd estimate_dot;  ///< d/dt of the estimates, est:: layout (4 + 4 N)

  // --- status ---
  bool ok = true;                ///< false: outside a barrier or non-finite result
  const char* failure = "";      ///< static message when !ok
  /// What kind of failure when !ok: kOutsideConstraint (a barrier's domain (11)-(13) left),
  /// kSizeMismatch, kFailedPrecondition (rank(P) < 6, Assumption 4) or kNumericalFailure.
  /// A program branches on this, never on the message.
  StatusCode failure_code = StatusCode::kOk;

  // --- diagnostics: constraints ---
  double d_eL = 0.0, eta_eL = 0.0;   ///< (7), (15)
  Eigen::VectorXd d_ei, eta_ei;      ///< (8), (15) (N)
  Eigen::VectorXd d_eij, eta_eij;    ///< d_ij - vartheta_ij (13), (15), pairs i<j
  Eigen::VectorXd theta_ij;          ///< vartheta_ij (9), desired distances, pairs i<j
  Eigen::VectorXd E_norm;            ///< ||E_i|| of (37) (N)
  std::vector<char> deadlock;        ///< Remark 4 deadlock detected for vehicle i (N)
  int deadlock_count = 0;            ///< vehicles in deadlock at this step
  int barrier_clipped = 0;           ///< C13: measured errors projected onto a funnel this step

  // --- diagnostics: payload loop ---
  Vec3 alpha_pL = Vec3::Zero();      ///< (18)
  Vec3 alpha_dot_pL = Vec3::Zero();  ///< exact time derivative of (18)
  Vec3 z_2L = Vec3::Zero();          ///< v_L - alpha_pL
  Vec3 F_dL = Vec3::Zero();          ///< (21), world frame [N]
  Vec3 z_3L = Vec3::Zero();          ///< Theta_L - Theta_dL (yaw wrapped)
  Vec3 z_4L = Vec3::Zero();          ///< Theta_dot_L - alpha_ThetaL
  Vec3 M_dL = Vec3::Zero();          ///< (27), payload frame [N m]
  double Xi_L = 0.0;                 ///< (77)
  Eigen::Matrix3Xd T_d;              ///< T_di e_di of (35), payload frame (3 x N) [N]
  Eigen::VectorXd T_d_norm;          ///< ||T_di e_di|| (N) [N]

  // --- diagnostics: UAV loops ---
  Eigen::Matrix3Xd alpha_pi;         ///< (38) (3 x N)
  Eigen::Matrix3Xd alpha_dot_pi;     ///< exact time derivative of (38) (3 x N)
  Eigen::Matrix3Xd z_2i;             ///< v_i - alpha_pi (3 x N)
  Eigen::Matrix3Xd u_i;              ///< (41) (3 x N)
  Eigen::Matrix3Xd Theta_di;         ///< (phi_di (86), theta_di (87), psi_di) (3 x N)
  Eigen::Matrix3Xd z_3i;             ///< Theta_i - Theta_di (yaw wrapped) (3 x N)
  Eigen::Matrix3Xd z_4i;             ///< Theta_dot_i - alpha_Thetai (3 x N)
  Eigen::VectorXd Xi_i;              ///< (89) (N)
  Eigen::Matrix3Xd Theta_ci;         ///< corrected: filtered attitude command (3 x N)

  /// Sized for a team of num_uavs under the variant of `params`: estimate_dot has
  /// estimate_count(params, num_uavs) entries, the layout the step checks.
  ControllerOutput(const ControllerParams& params, int num_uavs);
  /// The same with the length of estimate_dot given (estimate_count(params, num_uavs); a
  /// step refuses any other length). There is no default for it: the layout is the variant's.
  ControllerOutput(int num_uavs, int estimate_count);
  /// Empty (no vehicle), to be assigned a sized output.
  ControllerOutput() : ControllerOutput(0, 0) {}
  int num_uavs() const { return static_cast<int>(F.size()); }
};

/// Scratch sized once from the known model (holds the factorised allocation of (35)).
struct ControllerWorkspace {
  explicit ControllerWorkspace(const ControllerModel& model);
  int num_uavs = 0;
  int rank_P = 0;                      ///< rank of P (14); Assumption 4 needs 6
  Eigen::MatrixXd P;                   ///< (14), 6 x 3N
  Eigen::MatrixXd P_pinv;              ///< P^T (P P^T)^{-1} of (35), 3N x 6
  Eigen::Matrix<double, 6, 6> PPt = Eigen::Matrix<double, 6, 6>::Zero();  ///< P P^T of (35) (C16)
  Eigen::VectorXd t;                   ///< stacked T_di e_di (3N)
  // Pair scratch (implementation-defined): per pair value/derivative of contributions.
  Eigen::Matrix3Xd E, E_dot;           ///< E_i and its time derivative (3 x N)
  Eigen::VectorXd bracket, bracket_dot;  ///< bracket of (38) and its derivative (N)
  Eigen::VectorXd t_ref;               ///< corrected: the formation's tensions (3N)
  Eigen::Matrix3Xd u_ref;              ///< corrected, C5 and C16: the formation's cable directions, payload frame (3 x N)
  Eigen::Matrix3Xd f_sep, f_sep_dot;   ///< corrected: separation terms of alpha_pi (3 x N)
  /// corrected, per pair k = pair_index(i, j, N): n_ij and its rate (3 x N(N-1)/2), and
  /// the pair's scalars, one column each (N(N-1)/2 x 8, implementation-defined).
  Eigen::Matrix3Xd pair_n, pair_n_dot;
  Eigen::MatrixXd pair_scalar;
  /// Parameter-only constants, cached per vehicle and keyed by the parameter they come
  /// from (recomputed whenever it differs, so a workspace reused with other gains stays
  /// right): tan(tilt_max_i) of C1, for tilt_max_key[i] == tilt_max_i[i] (NaN: not yet).
  Eigen::VectorXd tilt_max_key, tan_tilt_max;
};

/// One controller evaluation; dispatches on params.variant.
/// params must be resolved (per-vehicle vectors of size N; see resolve_controller_params);
/// every size is checked first (out.ok false and out.failure naming what to size otherwise).
/// The caller integrates estimate_dot; controller_model.h's Controller/ControllerData do it.
/// [in] estimates: est:: layout. [out] out: commands, estimate_dot, diagnostics.
/// No heap allocation, no I/O.
void controller_step(const ControllerParams& params, const ControllerModel& model,
                     const ReferenceSample& ref, const Measurement& meas,
                     const Eigen::VectorXd& estimates, ControllerWorkspace& ws,
                     ControllerOutput& out);

}  // namespace cotrans
