#pragma once
// References of time with exact derivatives, the desired formation and the constraint
// bounds Omega(t). Filled in place, no allocation after construction.
//
// Paper: Section V (the look-ahead formation e_di, p_di = p_dL + R(Theta_dL) r_i - l_i e_di,
// Omega(t)), eq. (3) for R(Theta). Every signal is a truncated Taylor series in t built from
// the reference expressions (cotrans/expression.h), so each derivative is exact.
// Departures from the paper (docs/paper-notes.md, "References and formation"):
//  - e_di is a world-frame vector here (Section V's initial condition uses it so); the
//    paper's e_i in (1), (2), (35) is the payload-frame R(Theta_L)^T n_i.
//  - Hover fallback of the look-ahead rule: when ||p_dL(t) - p_dL(t + varpi)|| is below
//    formation.hover_distance, the norm in the denominators is replaced by a smooth (C-inf)
//    blend towards hover_distance, so e_di tends to the vertical cable (0, 0, 1) at hover
//    instead of the rule's 0/0; above hover_distance the rule is exactly Section V's.
//  - e_di3 is computed as sqrt(1 - e_di1^2 - e_di2^2), which equals Section V's
//    sqrt(1 - phi^2 + phi^2 |dz|^2 / ||d||^2) whenever the blend is inactive, and keeps e_di
//    a unit vector inside the blend.
//  - The balanced rule (the default; docs/paper-notes.md, "Balanced formation") replaces Section
//    V's look-ahead directions by
//    the directions of the minimum-norm allocation (35) of the reference wrench plus an
//    internal force in null(P) (see FormationSpec and docs/paper-notes.md, "Balanced
//    formation"); p_di keeps Section V's form p_dL + R(Theta_dL) r_i - l_i e_di.
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cotrans/expression.h"
#include "cotrans/model.h"
#include "cotrans/reference_path.h"
#include "cotrans/rotation.h"

namespace cotrans {

/// Highest time derivative carried for every reference signal (index 0 = value).
inline constexpr int kRefOrder = 4;
using RefJet3 = Eigen::Matrix<double, 3, kRefOrder + 1>;   ///< column k = k-th derivative
using RefJet1 = Eigen::Matrix<double, 1, kRefOrder + 1>;

/// Highest derivative carried for the signals a formation is built from (p_dL, Theta_dL):
/// a formation derived from the reference acceleration (the balanced rule) needs two
/// more derivatives than the kRefOrder of p_di.
inline constexpr int kFormationOrder = kRefOrder + 2;
using FormationJet3 = Eigen::Matrix<double, 3, kFormationOrder + 1>;  ///< column k = k-th derivative

/// Omega(t) = (start - end) exp(-rate t) + end, for one constraint family.
struct BoundSpec {
  double start = 1.0;
  double end = 0.1;
  double rate = 0.1;
};
/// Values and derivatives of Omega at t (index k = k-th derivative).
RefJet1 bound_jet(const BoundSpec& spec, double t);

/// The four constraint families of (11)-(13).
struct ConstraintSpec {
  BoundSpec payload{7.8, 0.2, 0.4};           ///< Omega_dHL of (11)
  BoundSpec uav{7.8, 0.2, 0.4};               ///< Omega_dHi of (12)
  BoundSpec separation_upper{2.0, 0.1, 0.1};  ///< Omega_Hij of (13)
  BoundSpec separation_lower{1.8, 0.1, 0.15}; ///< Omega_Wij of (13)
};

/// kLookahead: Section V's e_di (every cable the same direction, from p_dL(t) - p_dL(t + varpi)).
/// kBalanced (the default; docs/paper-notes.md, "Balanced formation"): e_di and T_di from the
/// allocation (35) of the reference wrench, with P of (14):
///   t = P^T (P P^T)^{-1} [R_dL^T F_ref; M_ref] + t_int  (stacked t_i, payload frame),
///   F_ref = m_L (g e_z - p''_dLf)                      (world; p_dLf = p_dL_formation),
///   M_ref = -(J_n w'_d + w_d x J_n w_d),  w_d = Psi(Theta_dL) Theta'_dL   (payload frame),
///   T_di = ||t_i||,  e_di = R(Theta_dL) t_i / ||t_i||  (world, UAV -> attachment point),
/// so that with the UAVs on p_di the cables hold the payload on p_dLf (and on Theta_dL when
/// J_n = J_L) with T_di: a statically and dynamically consistent formation. t_int is a
/// constant internal force in null(P) (P t_int = 0) that leans every cable outward:
///   u_i = -h_i,  h_i = the unit horizontal (x_L, y_L) direction of r_i - mean_j r_j,
///   t_int = spread (m_L g / N) sqrt(N) Pi u / ||Pi u||,  Pi = I - P^T (P P^T)^{-1} P,
/// i.e. an internal force of RMS size spread * m_L g / N per cable (exactly that, along -h_i,
/// for a team symmetric enough that u is already in null(P); at hover the cables then lean
/// atan(spread) from vertical). u_i points inward because t_i is the force the cable exerts
/// on its UAV direction-wise: the UAV sits at a_i - l_i e_di, outward of a_i.
enum class FormationRule { kLookahead, kBalanced };

/// How the desired cable directions e_di (and so p_di) are made.
struct FormationSpec {
  FormationRule rule = FormationRule::kBalanced;
  double phi = 0.35;        ///< Section V's varphi_i (lookahead rule)
  double lookahead = 2.0;   ///< Section V's varpi_dL,i [s] (lookahead rule)
  /// Balanced rule: RMS internal force per cable as a fraction of m_L g / N (>= 0); at
  /// hover a symmetric team's cables lean atan(spread) from vertical. The default 0.5
  /// (26.6 deg) is justified in docs/paper-notes.md, "Balanced formation".
  double spread = 0.5;
  /// Balanced rule: which internal forces the spread is drawn from (docs/paper-notes.md,
  /// "The formation's internal force"). kProjected (the default): u projected onto all of
  /// null(P), as above; at attachment points of different heights the result has vertical
  /// parts, which move weight between the cables. kHorizontal: u projected onto the
  /// internal forces with no vertical component, so every cable keeps the vertical load of
  /// the wrench alone and a steady load the formation leans into cannot turn a cable
  /// horizontal through the spread (they span at least 2N - 5 dimensions; a team whose u
  /// has no part in them is refused at set-up, naming the key).
  enum class InternalForce { kProjected, kHorizontal };
  InternalForce internal_force = InternalForce::kProjected;
  /// Balanced rule: the nominal payload inertia J_n [kg m^2] (payload frame) used for the
  /// moment M_ref the attitude reference needs. The team does not know J_L (Assumption 3),
  /// so the default is zero: M_ref = 0, the attitude loop supplies the moment by feedback.
  /// It changes nothing while Theta_dL is constant (w_d = 0).
  Mat3 nominal_inertia = Mat3::Zero();
  /// Lookahead rule: below this look-ahead displacement ||p_dL(t) - p_dL(t + lookahead)||
  /// the cable direction blends smoothly (C-infinity, exact derivatives) to vertical; at and
  /// above it the rule is exactly Section V's [m]. Must be > 0. Section V's displacement
  /// never falls below 0.55 m, so the default leaves it untouched; a path slower than
  /// hover_distance / lookahead (0.125 m/s) hangs its cables closer to vertical. Derivatives
  /// of e_di inside the blend scale as (d/dt ||d|| / hover_distance)^k.
  double hover_distance = 0.25;
  /// Bandwidth lambda of the critically damped low-pass filter (lambda / (s + lambda))^m
  /// applied to p_dL for rules built from the reference acceleration; 0 = no filter [rad/s].
  /// The lookahead rule takes no filter (it needs p_dL(t + lookahead), which a causal filter
  /// does not provide). The constraint reference p_dL is never filtered.
  double filter_bandwidth = 0.0;
  int filter_order = 4;     ///< m of that filter, 1..kMaxFilterOrder

  /// Balanced rule: where the formation starts (docs/paper-notes.md, "A formation that
  /// starts where the team is"). kInitial (the default): at t = 0 the reference is the
  /// team's initial configuration relative to the payload (vartheta_ij(0) = d_ij(0),
  /// e_di(0) = e_i(0), p_di(0) - p_dL(0) = p_i(0) - p_L(0)) and blends into the balanced
  /// formation over start_blend_time with a C^4 polynomial (exact derivatives to
  /// kRefOrder); kBalanced: the balanced formation from t = 0 (the behaviour before).
  /// Without start_cable_direction (a generator made outside finalize_scenario) it is
  /// kBalanced.
  enum class Start { kInitial, kBalanced };
  Start start = Start::kInitial;
  /// Blend time [s]; 0 = derived: the larger of one pendulum period 2 pi sqrt(l_max / g)
  /// and the time in which the blend's peak speed (2.46 D / T for a largest displacement
  /// D) stays below 0.5 m/s.
  double start_blend_time = 0.0;
  /// The initial configuration (set by finalize_scenario from the initial state; not a
  /// scenario key): world-frame cable directions n_i(0) (UAV -> attachment point) and the
  /// payload attitude Theta_L(0).
  std::vector<Vec3> start_cable_direction;
  Vec3 start_payload_euler = Vec3::Zero();
};

/// Largest order m of the formation's low-pass filter.
inline constexpr int kMaxFilterOrder = 8;

/// Reference trajectories as expressions of t (parsed and differentiated exactly), or the
/// payload path from data or code (payload_path).
struct ReferenceSpec {
  std::array<std::string, 3> payload_position{"0", "0", "0"};  ///< x_dL, y_dL, z_dL
  /// When set, p_dL(t) comes from this source (waypoints, a planner: reference_path.h)
  /// and payload_position is not used. Not a scenario key (the core reads no files).
  std::shared_ptr<const PathSource> payload_path;
  std::array<std::string, 3> payload_euler{"0", "0", "0"};     ///< phi_dL, theta_dL, psi_dL
  std::vector<std::string> uav_yaw{"0"};  ///< psi_di: one for all, or one per vehicle
  FormationSpec formation;
};

/// Everything the controller needs from the references at one instant.
struct ReferenceSample {
  double t = 0.0;
  RefJet3 p_dL;                  ///< payload position reference and derivatives
  RefJet3 Theta_dL;              ///< payload attitude reference (phi, theta, psi) and derivatives
  std::vector<RefJet1> psi_di;   ///< UAV yaw references
  std::vector<RefJet3> p_di;     ///< desired UAV positions p_dL + R(Theta_dL) r_i - l_i e_di
  std::vector<RefJet3> e_di;     ///< desired cable directions, world frame, unit
  /// Reference cable tensions T_di [N] and derivatives (balanced rule; the feedforward a
  /// law may use). Zero for the lookahead rule, which defines directions only.
  std::vector<RefJet1> T_ref;
  RefJet1 Omega_dHL, Omega_dHi, Omega_Hij, Omega_Wij;  ///< constraint bounds
  /// The payload path the formation is built from, to kFormationOrder: p_dL itself, or its
  /// low-pass-filtered version when formation.filter_bandwidth > 0.
  FormationJet3 p_dL_formation;
  FormationJet3 Theta_dL_formation;  ///< Theta_dL to kFormationOrder
  explicit ReferenceSample(int num_uavs = 0);
};

/// Team geometry the formation needs (the rest of the model stays out of the references).
struct FormationGeometry {
  std::vector<Vec3> r_i;    ///< attachment points, payload frame L [m]
  std::vector<double> l_i;  ///< cable lengths [m]
  double m_L = 0.0;         ///< payload mass [kg] (rules built from the reference wrench)
  double g = 9.81;          ///< gravity, along +z [m/s^2]
  int num_uavs() const { return static_cast<int>(r_i.size()); }
};
FormationGeometry formation_geometry(const Model& model);

/// Why a reference could not be evaluated (a domain fault of one expression at one time).
struct ReferenceFault {
  enum class Signal {
    kNone,
    kPayloadPosition,  ///< reference.payload_position[index]
    kPayloadPath,      ///< reference.payload_path: the source is not defined at t
    kPayloadEuler,     ///< reference.payload_euler[index]
    kUavYaw,           ///< reference.uav_yaw[index]
    kSampleSize,       ///< the ReferenceSample was made for another number of vehicles
    kFilterState,      ///< a filter is configured but no filter state was passed
    /// Balanced rule: cable `index` of the allocation does not hang below its UAV
    /// (cable_e_z <= 0) or carries no tension (cable_tension ~ 0): the reference asks for a
    /// wrench taut cables cannot give (e.g. accelerating downwards faster than g).
    kFormationCable,
  };
  Signal signal = Signal::kNone;
  int index = 0;
  double t = 0.0;  ///< time the expression was evaluated at (t, or t + lookahead)
  Expression::EvalStatus status;
  double cable_e_z = 0.0;      ///< kFormationCable: z component of e_di (world, down > 0)
  double cable_tension = 0.0;  ///< kFormationCable: T_di = ||t_i|| [N]
};

/// Critically damped low-pass filter of order m and bandwidth lambda applied to each axis of
/// p_dL: Y(s) = (lambda / (s + lambda))^m P(s), i.e. the ODE
///   sum_{k=0}^{m} C(m,k) lambda^(m-k) y^(k) = lambda^m p_dL(t).
/// Its state x = (y, y', ..., y^(m-1)) per axis (x[m a + k] = k-th derivative of axis a) is
/// integrated by the simulation alongside the plant; every derivative of y follows exactly
/// from the state and the ODE: y^(j) = x_j for j < m, and for j >= m
///   y^(j) = lambda^m p_dL^(j-m) - sum_{k<m} C(m,k) lambda^(m-k) y^(k+j-m).
/// Unity DC gain, no overshoot (critically damped), group delay m / lambda.
class ReferenceFilter {
 public:
  /// p_dL: the three axis expressions x_dL, y_dL, z_dL, or (when `path` is set) the path
  /// source, which then replaces them. Checked by ReferenceGenerator::create: 0 < lambda,
  /// 1 <= m <= kMaxFilterOrder.
  ReferenceFilter(std::vector<Expression> p_dL, double lambda, int m,
                  std::shared_ptr<const PathSource> path = nullptr);

  int order() const { return m_; }
  double bandwidth() const { return lambda_; }
  int state_size() const { return 3 * m_; }

  /// How initial_state() started the filter.
  enum class Start {
    kSteadyState,  ///< warm start: the response to p_dL extended back in time (no transient)
    kMatched,      ///< p_dL had a domain fault before t0: y = p_dL(t0), y' = p_dL'(t0), rest 0
    kFailed,       ///< p_dL cannot be evaluated at t0 (fault set)
  };
  /// Fills x (state_size() doubles) at t0 with the filter's steady-state response to p_dL
  /// extended backwards in time: integrated by RK4 from t0 - 40/lambda, long enough for any
  /// start transient to decay by e^-40 (40)^(m-1)/(m-1)! < 2e-10. The filtered path then has
  /// no start transient (matching derivatives at t0 instead would inject the reference's
  /// high-frequency derivatives, e.g. 0.01 sin(25 t)''' = 156 m/s^3, into the state).
  Start initial_state(double t0, double* x, ReferenceFault* fault = nullptr) const;
  /// xdot = f(t, x) of the filter ODE. No allocation.
  bool derivative(double t, const double* x, double* xdot, ReferenceFault* fault = nullptr) const;
  /// y and its derivatives 0..kFormationOrder at t from the state x. No allocation.
  bool output(double t, const double* x, FormationJet3& y, ReferenceFault* fault = nullptr) const;

  // The same three calls split at the input p_dL, for a caller that already holds p_dL at t
  // (docs/benchmarks.md): each gives its counterpart's result bit for bit.
  /// p_dL(t), the three axes' values (u holds 3 doubles); false on a domain fault.
  bool input(double t, double* u, ReferenceFault* fault = nullptr) const;
  /// derivative() with the input u = input(t) given: RK4's two mid-point stages share
  /// t + h/2, and a step's last stage is the next step's first.
  void derivative_from_input(const double* u, const double* x, double* xdot) const;
  /// output() with p_dL's Taylor coefficients at t given, u[a][k] = p_dL,a^(k)(t) / k! for
  /// k = 0..kFormationOrder - order() (none read when that is negative): coefficients of a
  /// higher-order evaluation are the same numbers, so the generator's own p_dL serves.
  void output_from_input(const double* const* u, const double* x, FormationJet3& y) const;

 private:
  std::vector<Expression> p_dL_;  ///< 3 axes
  std::shared_ptr<const PathSource> path_;  ///< replaces p_dL_ when set
  double lambda_;
  int m_;
  std::array<double, kMaxFilterOrder> a_{};  ///< C(m,k) lambda^(m-k), k = 0..m-1
  double b_ = 0.0;                           ///< lambda^m
};

/// A steady force the balanced formation carries besides the path's own wrench (world frame,
/// in the convention of the reference wrench m_L (g e_z - p''_dL): the force the cables
/// must supply, here for an outside load such as a mean wind's drag): value, rate and
/// acceleration at time t0, extrapolated as f0 + f1 (t - t0) + f2 (t - t0)^2 / 2. The
/// corrected controller's C14 supplies it (formation_load() in control/controller.h).
struct FormationLoad {
  double t0 = 0.0;
  Vec3 f0 = Vec3::Zero(), f1 = Vec3::Zero(), f2 = Vec3::Zero();
};

/// Builds every reference signal at a time t: p_dL, Theta_dL, psi_di, the formation e_di and
/// p_di, the bounds Omega, each with exact derivatives. Immutable after create(); sample()
/// is const, allocation-free and thread-safe.
///
/// Formation rules: "lookahead" (Section V) and "balanced" (see FormationRule),
/// the latter built from p_dL_formation / Theta_dL_formation (the filtered path when a
/// filter is configured) and the geometry m_L, g, r_i; it needs rank(P) = 6 (Assumption 4).
class ReferenceGenerator {
 public:
  /// Parses the expressions and checks the spec against the geometry. On failure returns
  /// nothing and sets *error to a message naming the field, e.g.
  /// "reference.payload_position[1]: unknown function 'sine' at column 5; known: ...".
  static std::optional<ReferenceGenerator> create(const ReferenceSpec& spec,
                                                  const FormationGeometry& geometry,
                                                  const ConstraintSpec& constraints,
                                                  std::string* error);

  int num_uavs() const { return geometry_.num_uavs(); }
  const ReferenceSpec& spec() const { return spec_; }
  const FormationGeometry& geometry() const { return geometry_; }
  const ConstraintSpec& constraints() const { return constraints_; }
  /// The formation's low-pass filter, or nullptr when formation.filter_bandwidth == 0.
  const ReferenceFilter* filter() const { return filter_ ? &*filter_ : nullptr; }

  /// Balanced rule: the constant internal force t_int (stacked t_i, payload frame, 3N) [N];
  /// empty for the lookahead rule. P t_int = 0.
  const Eigen::VectorXd& internal_force() const { return t_int_; }
  /// The start blend's duration [s] (0: no blend, the formation is balanced from t = 0).
  double start_blend_time() const { return blend_T_; }

  /// A sample sized for this team.
  ReferenceSample make_sample() const { return ReferenceSample(num_uavs()); }

  /// Fills `out` (made by make_sample()) at time t. `filter_state` is the filter's state at t
  /// (required when filter() != nullptr, ignored otherwise). `load`: a steady force the
  /// balanced formation leans into (ignored by the lookahead rule; nullptr: none). Returns
  /// false on a domain fault of an expression, described by *fault (out is then partly
  /// filled). No allocation.
  bool sample(double t, ReferenceSample& out, ReferenceFault* fault = nullptr,
              const double* filter_state = nullptr, const FormationLoad* load = nullptr) const;

  /// Message for a fault, naming the scenario key, the expression and the time, e.g.
  /// "reference.payload_position[2]: log of a non-positive value (-0.5) at column 1 of
  /// 'log(t - 1)', at t = 0.500000 s".
  std::string describe(const ReferenceFault& fault) const;

 private:
  ReferenceGenerator() = default;
  friend struct ReferenceSteps;  // create()'s and sample()'s named steps (reference.cc)
  std::string prepare_balanced();  // builds pinv_i_ and t_int_; a message on failure

  ReferenceSpec spec_;
  FormationGeometry geometry_;
  ConstraintSpec constraints_;
  std::vector<Expression> p_dL_;      ///< x_dL, y_dL, z_dL
  std::vector<Expression> Theta_dL_;  ///< phi_dL, theta_dL, psi_dL
  std::vector<Expression> psi_di_;    ///< one for all, or one per vehicle
  std::optional<ReferenceFilter> filter_;
  // Balanced rule: rows 3i..3i+2 of P^T (P P^T)^{-1} of (35), one 3 x 6 block per cable,
  // and the internal force t_int (3N).
  std::vector<Eigen::Matrix<double, 3, 6>> pinv_i_;
  Eigen::VectorXd t_int_;
  // Start blend (FormationSpec::Start::kInitial): b(t) = 1 - S(t / blend_T_) multiplies the
  // constant offsets of the cable force (payload frame, 3N) and of p_di (world, 3N).
  std::string prepare_start_blend();
  double blend_T_ = 0.0;
  Eigen::VectorXd blend_dt_, blend_dp_;
  // Optimisation of sample() (docs/benchmarks.md): when every Theta_dL expression is a constant,
  // R(Theta_dL) of eq. (3) is the constant R_dL_const_ (no rotation series), and Theta_dL's
  // jet is the constant Theta_dL_const_ (evaluated once).
  bool attitude_constant_ = false;
  Mat3 R_dL_const_ = Mat3::Identity();
  FormationJet3 Theta_dL_const_ = FormationJet3::Zero();
  // psi_di_[k] is a constant (its jet evaluated once into psi_const_[k]).
  std::vector<char> psi_is_const_;
  std::vector<RefJet1> psi_const_;
  // constraints_.uav equals constraints_.payload: Omega_dHi is Omega_dHL.
  bool uav_bound_is_payload_ = false;
};

}  // namespace cotrans
