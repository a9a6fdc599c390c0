#pragma once
// Formation generator: a ready scenario for any team size N >= 3.
//
//   TeamSpec => Scenario: a payload of given shape and size with N attachment points on its
//   rim, the team and its cables, a reference path flown with the balanced formation
//   (reference.h), the initial state exactly on the reference at t = 0 (or rigidly offset
//   from it), and the constraint funnels (11)-(13) chosen for the team by a documented rule.
//
// Shared by tests, benchmarks and `cotrans init N`. Core library: no files, no YAML.
//
// Paper: the team and payload parameters default to Section V's (m_i = 1 kg,
// J_i = diag(0.109, 0.103, 0.0625) kg m^2, F_Mi = 75 N, l_i = 2.5 m, m_L = 2 kg); the
// funnels keep Section V's shapes Omega = (start - end) e^(-rate t) + end and rates; the
// attachment points, the payload's shape and the path are not the paper's (Section V's
// irregular team is scenarios/paper.yaml). The rule behind every choice is documented at
// its field and in docs/paper-notes.md, "Balanced formation".
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cotrans/model.h"
#include "cotrans/reference.h"
#include "cotrans/scenario.h"
#include "cotrans/state.h"

namespace cotrans {

/// What to generate. Every field has a default; `cotrans init` sets num_uavs.
struct TeamSpec {
  int num_uavs = 4;  ///< N >= 3

  // --- payload ---
  enum class Shape {
    kBox,    ///< a box with sides box_sides
    kPrism,  ///< a regular polygon prism (prism_sides sides, circumradius prism_radius)
  };
  Shape shape = Shape::kBox;
  Vec3 box_sides = Vec3(1.0, 0.8, 0.4);  ///< box: side lengths along x_L, y_L, z_L [m]
  int prism_sides = 0;                   ///< prism: polygon sides (>= 3); 0 = N
  double prism_radius = 0.5;             ///< prism: circumradius of the polygon [m]
  double prism_height = 0.4;             ///< prism: extent along z_L [m]
  double payload_mass = 2.0;             ///< m_L [kg] (Section V)
  /// J_L [kg m^2]; unset: the uniform solid of the shape (solid_inertia()).
  std::optional<Mat3> payload_inertia;

  // --- team: one value for every vehicle. A heterogeneous team: edit the generated
  // Scenario's model and call place_on_reference() and choose_funnels() again. ---
  double uav_mass = 1.0;                          ///< m_i [kg] (Section V)
  Vec3 uav_inertia = Vec3(0.109, 0.103, 0.0625);  ///< diag J_i [kg m^2] (Section V)
  double max_thrust = 75.0;                       ///< F_Mi [N] (Section V)
  double cable_length = 2.5;                      ///< l_i [m] (Section V)

  // --- reference ---
  /// p_dL(t) [m], world frame, z down: a gentle path, 0.2 m/s forward with a 1.5 m, 63 s
  /// sway and a slow climb (accelerations below 0.02 m/s^2); it starts moving, so the
  /// initial velocities are not zero.
  std::array<std::string, 3> path{"0.2*t", "1.5*sin(0.1*t)", "-2 - 0.02*t"};
  std::array<std::string, 3> payload_euler{"0", "0", "0"};  ///< Theta_dL(t) [rad]
  std::string uav_yaw = "0";                                 ///< psi_di(t), every vehicle [rad]
  FormationSpec formation;  ///< default: balanced, spread 0.5, no filter
  double duration = 40.0;   ///< simulated time [s]

  // --- initial state and funnels ---
  /// The whole team starts rigidly displaced by this from its reference at t = 0 [m]
  /// (zero: exactly on it); every tracking error starts at |initial_offset|.
  Vec3 initial_offset = Vec3::Zero();
  double tracking_end = 0.2;    ///< final bound of Omega_dHL, Omega_dHi [m] (Section V)
  double separation_end = 0.2;  ///< final bound of Omega_Hij, Omega_Wij [m]
  /// Smallest distance two UAVs may come to: the lower separation funnel keeps
  /// vartheta_ij(t) - Omega_Wij(t) >= clearance along the whole reference [m]. Unset:
  /// vehicle_clearance(uav_mass).
  std::optional<double> clearance;
};

/// The clearance of two vehicles of mass m_i [kg]: 0.6 m for Section V's 1 kg vehicle (two
/// ~0.25 m vehicle radii and 0.1 m), scaled with the vehicle's size by geometric similarity,
/// 0.6 m (m_i / 1 kg)^(1/3): 0.19 m for a 30 g vehicle, 1.03 m for a 5 kg one.
double vehicle_clearance(double uav_mass);

/// The spec's clearance: the given one, else vehicle_clearance(uav_mass).
double clearance_of(const TeamSpec& spec);

/// The attachment points r_i (payload frame): N points evenly spaced by arc length along
/// the rim of the payload's top face (z_L = -height / 2, z down, so the payload hangs below
/// them), the first on the +x_L axis (box) or on the first polygon vertex (prism),
/// proceeding from +x_L towards +y_L. Coplanar points give rank(P) = 6 whenever they are not
/// collinear (three non-collinear points already resist any wrench), so no height offsets
/// are needed. Precondition: N >= 1.
std::vector<Vec3> attachment_points(const TeamSpec& spec);

/// The payload's drawing shape (PayloadShape) of the spec.
PayloadShape payload_shape(const TeamSpec& spec);

/// Inertia of the uniform solid box or prism of mass payload_mass about its centre of mass,
/// payload frame [kg m^2].
Mat3 solid_inertia(const TeamSpec& spec);

/// The team exactly on a reference sample: the payload on (p_dL, Theta_dL) with the
/// reference's velocity and angular velocity w = Psi(Theta_dL) Theta'_dL; UAV i on p_di with
/// velocity p'_di and cable direction e_di; each UAV tilted so that its thrust gives exactly
/// p''_di with the cable pulling T_di e_di (balanced rule):
///   F_i R_i e_z = u_i = m_i (g e_z - p''_di) + T_di e_di   (eq. (1) solved for the thrust),
/// yaw psi_di, and the body angular velocity that keeps R_i e_z on u_i / ||u_i|| to first
/// order. For the lookahead rule (T_ref = 0) the cable term is left out.
struct FormationPose {
  InitialCondition initial;
  std::vector<double> thrust;  ///< F_i = ||u_i|| [N]
};
FormationPose pose_on_reference(const Model& model, const ReferenceSample& ref);

/// Samples the scenario's reference at t = 0 (the filter warm-started) and sets
/// s.initial = pose_on_reference(...), translated by `offset` [m] (positions only).
/// Returns false with *error naming the problem (a reference that cannot be built or
/// sampled, or a balanced-formation cable fault).
bool place_on_reference(Scenario& s, const Vec3& offset, std::string* error);

/// What the funnel rule saw along the reference (sampled every 0.05 s over the duration).
struct FormationSurvey {
  double min_distance = 0.0;      ///< min over t and pairs of vartheta_ij(t) [m]
  int min_pair_i = 0, min_pair_j = 0;  ///< that pair (0-based)
  double min_distance_time = 0.0;  ///< when [s]
  double max_cable_angle = 0.0;    ///< max over t, i of the angle of e_di from vertical [rad]
  double min_tension = 0.0;        ///< min over t, i of T_di [N] (balanced rule)
  double max_thrust_ratio = 0.0;   ///< max over t, i of ||u_i|| / F_Mi (pose_on_reference)
};

/// Walks the reference over [0, s.duration] every 0.05 s (integrating the formation filter
/// by RK4 when there is one). Returns false with *error on a reference fault.
bool survey_formation(const Scenario& s, FormationSurvey& out, std::string* error);

/// The funnel rule, for a team whose initial errors are all |offset|:
///   Omega_dHL, Omega_dHi: start = 1 m + 2 |offset|, end = tracking_end, rate 0.4 1/s
///     (Section V's rate: the funnel halves its excess every 1.7 s);
///   Omega_Hij:            start = 1 m, end = separation_end, rate 0.1 1/s (Section V);
///   Omega_Wij:            start = min(1 m, vartheta_min - clearance),
///                         end = separation_end, rate 0.15 1/s (Section V's rate),
/// so that two UAVs on the lower edge of their separation funnel are never closer than
/// `clearance` (the paper's 0 < Omega_Wij < vartheta_ij, with a margin). Fails with *error
/// when vartheta_min - clearance < separation_end (the formation itself puts two UAVs too
/// close: raise formation.spread, enlarge the payload or shorten the team).
bool choose_funnels(const TeamSpec& spec, const FormationSurvey& survey, ConstraintSpec& out,
                    std::string* error);

/// The payload `cotrans init N` gives a team of more than 8 vehicles (the default 1 x 0.8 m
/// box has room for about 10): a regular N-gon prism whose circumradius puts neighbouring
/// UAVs (at hover, cables leaning atan(spread) outward) 1.5 m apart, and a mass of
/// 2 kg x N / 8 (every vehicle keeps the N = 8 team's share of the load). Reads num_uavs,
/// formation.spread, cable_length, prism_radius (kept if larger) and payload_mass; does
/// nothing for N <= 8. The benchmarks use it too, so they fly `cotrans init N`'s teams.
void scale_payload_to_team(TeamSpec& spec);

/// The whole scenario: model (attachment_points, solid_inertia unless given), drawing shape,
/// reference (path, balanced formation), controller {variant: corrected} with its default
/// gains, default simulation settings, initial state (place_on_reference with
/// initial_offset; rounding noise below 1e-14 in it set to 0) and funnels (choose_funnels),
/// finalized by finalize_scenario(). Warnings
/// (e.g. a thrust demand above 80 % of F_Mi along the reference) go to Scenario::warnings.
/// On failure returns nothing and sets *error.
std::optional<Scenario> generate_scenario(const TeamSpec& spec, std::string* error);

}  // namespace cotrans
