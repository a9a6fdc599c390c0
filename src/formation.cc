// Formation generator: attachment points, payload inertia, the team on its reference, the
// funnel rule, and the whole scenario (include/cotrans/formation.h).
//
// Paper: eq. (1) solved for the thrust that keeps a UAV on its reference (pose_on_reference),
// eq. (3) for R(Theta), eq. (66) for w = Psi(Theta) Theta', Section V's funnel shapes and
// rates, and the assumption 0 < Omega_Wij < vartheta_ij of (13) (choose_funnels).
#include "cotrans/formation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

#include "cotrans/control/controller.h"

namespace cotrans {
namespace {

// The rim polygon of the payload's top face, in the x_L-y_L plane, starting at the first
// attachment point and proceeding from +x_L towards +y_L.
std::vector<Eigen::Vector2d> rim(const TeamSpec& spec) {
  std::vector<Eigen::Vector2d> v;
  if (spec.shape == TeamSpec::Shape::kBox) {
    const double a = 0.5 * spec.box_sides.x(), b = 0.5 * spec.box_sides.y();
    v = {{a, 0.0}, {a, b}, {-a, b}, {-a, -b}, {a, -b}};
  } else {
    const int n = spec.prism_sides > 0 ? spec.prism_sides : spec.num_uavs;
    for (int k = 0; k < n; ++k) {
      const double phi = 2.0 * std::numbers::pi * k / n;
      v.emplace_back(spec.prism_radius * std::cos(phi), spec.prism_radius * std::sin(phi));
    }
  }
  return v;
}

double top_face_z(const TeamSpec& spec) {
  return -0.5 * (spec.shape == TeamSpec::Shape::kBox ? spec.box_sides.z() : spec.prism_height);
}

// Series-free derivative of the ZYX roll and pitch that put the body z axis on b3 at yaw psi:
// b' = Rz(psi)^T b3 = (c_phi s_theta, -s_phi, c_phi c_theta) (eq. (3)), so
// phi = -asin(b'_y), theta = atan2(b'_x, b'_z).
void tilt_for_axis(const Vec3& b3, const Vec3& b3_dot, double psi, double psi_dot, Vec3& Theta,
                   Vec3& Theta_dot) {
  const double c = std::cos(psi), s = std::sin(psi);
  Mat3 RzT;
  RzT << c, s, 0, -s, c, 0, 0, 0, 1;
  Mat3 RzT_dot;
  RzT_dot << -s, c, 0, -c, -s, 0, 0, 0, 0;
  RzT_dot *= psi_dot;
  const Vec3 b = RzT * b3;
  const Vec3 bd = RzT * b3_dot + RzT_dot * b3;
  const double by = std::clamp(b.y(), -1.0, 1.0);
  Theta = Vec3(-std::asin(by), std::atan2(b.x(), b.z()), psi);
  const double cphi = std::sqrt(std::max(1.0 - by * by, 1e-300));
  const double rho2 = std::max(b.x() * b.x() + b.z() * b.z(), 1e-300);
  Theta_dot = Vec3(-bd.y() / cphi, (b.z() * bd.x() - b.x() * bd.z()) / rho2, psi_dot);
}

}  // namespace

std::vector<Vec3> attachment_points(const TeamSpec& spec) {
  const std::vector<Eigen::Vector2d> v = rim(spec);
  const size_t n = v.size();
  std::vector<double> edge(n);
  double perimeter = 0.0;
  for (size_t k = 0; k < n; ++k) {
    edge[k] = (v[(k + 1) % n] - v[k]).norm();
    perimeter += edge[k];
  }
  const double z = top_face_z(spec);
  std::vector<Vec3> r;
  const int N = std::max(spec.num_uavs, 0);
  for (int i = 0; i < N; ++i) {
    double s = perimeter * i / N;  // arc length from the first point
    size_t k = 0;
    while (k + 1 < n && s > edge[k]) {
      s -= edge[k];
      ++k;
    }
    const double f = edge[k] > 0.0 ? std::min(s / edge[k], 1.0) : 0.0;
    Eigen::Vector2d p = v[k] + f * (v[(k + 1) % n] - v[k]);
    // Rounding noise of the walk (1e-16 where a point falls on an axis) is set to 0.
    for (int a = 0; a < 2; ++a) {
      if (std::fabs(p[a]) < 1e-12 * perimeter) p[a] = 0.0;
    }
    r.emplace_back(p.x(), p.y(), z);
  }
  return r;
}

PayloadShape payload_shape(const TeamSpec& spec) {
  PayloadShape shape;
  if (spec.shape == TeamSpec::Shape::kBox) {
    shape.kind = PayloadShape::Kind::kBox;
    shape.box_sides = spec.box_sides;
  } else {
    shape.kind = PayloadShape::Kind::kPrism;
    shape.vertices = rim(spec);
    shape.height = spec.prism_height;
  }
  return shape;
}

Mat3 solid_inertia(const TeamSpec& spec) {
  const double m = spec.payload_mass;
  if (spec.shape == TeamSpec::Shape::kBox) {
    const double a = spec.box_sides.x(), b = spec.box_sides.y(), c = spec.box_sides.z();
    return Vec3(m / 12 * (b * b + c * c), m / 12 * (a * a + c * c), m / 12 * (a * a + b * b))
        .asDiagonal();
  }
  // Prism: area moments of the polygon (shoelace sums; its centroid is the origin), then
  // J = m (area moment / area) plus the height's m h^2 / 12 about x_L and y_L.
  const std::vector<Eigen::Vector2d> v = rim(spec);
  double A = 0.0, Sxx = 0.0, Syy = 0.0, Sxy = 0.0;  // Sxx = int x^2 dA, ...
  for (size_t k = 0; k < v.size(); ++k) {
    const Eigen::Vector2d& p = v[k];
    const Eigen::Vector2d& q = v[(k + 1) % v.size()];
    const double cr = p.x() * q.y() - q.x() * p.y();
    A += 0.5 * cr;
    Sxx += cr * (p.x() * p.x() + p.x() * q.x() + q.x() * q.x()) / 12.0;
    Syy += cr * (p.y() * p.y() + p.y() * q.y() + q.y() * q.y()) / 12.0;
    Sxy += cr * (p.x() * q.y() + 2 * p.x() * p.y() + 2 * q.x() * q.y() + q.x() * p.y()) / 24.0;
  }
  const double h2 = spec.prism_height * spec.prism_height / 12.0;
  if (std::fabs(Sxy) < 1e-12 * (Sxx + Syy)) Sxy = 0.0;  // rounding noise of a symmetric polygon
  Mat3 J;
  J << m * (Syy / A + h2), -m * Sxy / A, 0.0,
       -m * Sxy / A, m * (Sxx / A + h2), 0.0,
       0.0, 0.0, m * (Sxx + Syy) / A;
  return J;
}

FormationPose pose_on_reference(const Model& model, const ReferenceSample& ref) {
  const int N = model.num_uavs();
  FormationPose pose;
  InitialCondition& ic = pose.initial;
  const Vec3 Theta_L = ref.Theta_dL.col(0);
  ic.payload_position = ref.p_dL.col(0);
  ic.payload_euler = Theta_L;
  ic.payload_velocity = ref.p_dL.col(1);
  ic.payload_angular_velocity = psi_matrix(Theta_L) * Vec3(ref.Theta_dL.col(1));  // Eq. (66)
  ic.cable_direction.resize(static_cast<size_t>(N));
  ic.uav_euler.resize(static_cast<size_t>(N));
  ic.uav_velocity.resize(static_cast<size_t>(N));
  ic.uav_angular_velocity.resize(static_cast<size_t>(N));
  pose.thrust.resize(static_cast<size_t>(N));
  const Vec3 e_z = Vec3::UnitZ();
  for (int i = 0; i < N; ++i) {
    const size_t ui = static_cast<size_t>(i);
    const double m_i = model.quadrotors[ui].mass;
    const RefJet3& p = ref.p_di[ui];
    const RefJet3& e = ref.e_di[ui];
    const RefJet1& T = ref.T_ref[ui];
    // Eq. (1) with p''_i = p''_di and the cable pulling T_di e_di:
    // sat(F_i) R_i e_z = m_i g e_z + T_di e_di - m_i p''_di =: u_i.
    const Vec3 u = m_i * (model.gravity * e_z - Vec3(p.col(2))) + T(0, 0) * Vec3(e.col(0));
    const Vec3 u_dot = -m_i * Vec3(p.col(3)) + T(0, 1) * Vec3(e.col(0)) + T(0, 0) * Vec3(e.col(1));
    const double F = u.norm();
    const Vec3 b3 = u / F;
    const Vec3 b3_dot = (u_dot - b3 * b3.dot(u_dot)) / F;
    Vec3 Theta, Theta_dot;
    tilt_for_axis(b3, b3_dot, ref.psi_di[ui](0, 0), ref.psi_di[ui](0, 1), Theta, Theta_dot);
    ic.cable_direction[ui] = e.col(0);
    ic.uav_euler[ui] = Theta;
    ic.uav_velocity[ui] = p.col(1);
    ic.uav_angular_velocity[ui] = psi_matrix(Theta) * Theta_dot;  // Eq. (66)
    pose.thrust[ui] = F;
  }
  return pose;
}

namespace {

// Reference samples along [0, duration] every dt, with the formation filter integrated by
// RK4 (substeps of dt / 10). visit(t, sample) returns false to stop.
template <class Visit>
bool walk_reference(const Scenario& s, double dt, std::string* error, Visit visit) {
  std::string err;
  auto gen = ReferenceGenerator::create(s.reference, formation_geometry(s.model), s.constraints,
                                        &err);
  if (!gen) {
    if (error) *error = err;
    return false;
  }
  const ReferenceFilter* f = gen->filter();
  const size_t n = f ? static_cast<size_t>(f->state_size()) : 0;
  std::vector<double> x(n), k1(n), k2(n), k3(n), k4(n), tmp(n);
  ReferenceFault fault;
  auto fail = [&]() {
    if (error) *error = gen->describe(fault);
    return false;
  };
  if (f && f->initial_state(0.0, x.data(), &fault) == ReferenceFilter::Start::kFailed) {
    return fail();
  }
  ReferenceSample ref = gen->make_sample();
  const long steps = static_cast<long>(std::ceil(s.duration / dt - 1e-9));
  for (long k = 0; k <= steps; ++k) {
    const double t = std::min(k * dt, s.duration);
    if (!gen->sample(t, ref, &fault, f ? x.data() : nullptr)) return fail();
    if (!visit(t, ref)) return true;
    if (!f || k == steps) continue;
    const double h = (std::min((k + 1) * dt, s.duration) - t) / 10.0;
    for (int sub = 0; sub < 10; ++sub) {
      const double ts = t + sub * h;
      bool ok = f->derivative(ts, x.data(), k1.data(), &fault);
      for (size_t j = 0; j < n; ++j) tmp[j] = x[j] + 0.5 * h * k1[j];
      ok = ok && f->derivative(ts + 0.5 * h, tmp.data(), k2.data(), &fault);
      for (size_t j = 0; j < n; ++j) tmp[j] = x[j] + 0.5 * h * k2[j];
      ok = ok && f->derivative(ts + 0.5 * h, tmp.data(), k3.data(), &fault);
      for (size_t j = 0; j < n; ++j) tmp[j] = x[j] + h * k3[j];
      ok = ok && f->derivative(ts + h, tmp.data(), k4.data(), &fault);
      if (!ok) return fail();
      for (size_t j = 0; j < n; ++j) x[j] += h / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
    }
  }
  return true;
}

}  // namespace

bool place_on_reference(Scenario& s, const Vec3& offset, std::string* error) {
  bool placed = false;
  const bool ok = walk_reference(s, 1.0, error, [&](double, const ReferenceSample& ref) {
    FormationPose pose = pose_on_reference(s.model, ref);
    pose.initial.payload_position += offset;
    s.initial = pose.initial;
    placed = true;
    return false;  // t = 0 only
  });
  return ok && placed;
}

bool survey_formation(const Scenario& s, FormationSurvey& out, std::string* error) {
  out = FormationSurvey{};
  out.min_distance = std::numeric_limits<double>::infinity();
  out.min_tension = std::numeric_limits<double>::infinity();
  const int N = s.model.num_uavs();
  const bool balanced = s.reference.formation.rule == FormationRule::kBalanced;
  return walk_reference(s, 0.05, error, [&](double t, const ReferenceSample& ref) {
    for (int i = 0; i < N; ++i) {
      const size_t ui = static_cast<size_t>(i);
      for (int j = i + 1; j < N; ++j) {
        const double d = (ref.p_di[ui].col(0) - ref.p_di[static_cast<size_t>(j)].col(0)).norm();
        if (d < out.min_distance) {
          out.min_distance = d;
          out.min_pair_i = i;
          out.min_pair_j = j;
          out.min_distance_time = t;
        }
      }
      const double ez = std::clamp(ref.e_di[ui](2, 0), -1.0, 1.0);
      out.max_cable_angle = std::max(out.max_cable_angle, std::acos(ez));
      if (balanced) out.min_tension = std::min(out.min_tension, ref.T_ref[ui](0, 0));
    }
    const FormationPose pose = pose_on_reference(s.model, ref);
    for (int i = 0; i < N; ++i) {
      const size_t ui = static_cast<size_t>(i);
      out.max_thrust_ratio =
          std::max(out.max_thrust_ratio, pose.thrust[ui] / s.model.quadrotors[ui].max_thrust);
    }
    return true;
  });
}

double vehicle_clearance(double uav_mass) { return 0.6 * std::cbrt(uav_mass / 1.0); }

double clearance_of(const TeamSpec& spec) {
  return spec.clearance.value_or(vehicle_clearance(spec.uav_mass));
}

bool choose_funnels(const TeamSpec& spec, const FormationSurvey& survey, ConstraintSpec& out,
                    std::string* error) {
  const double e0 = spec.initial_offset.norm();
  const BoundSpec tracking{1.0 + 2.0 * e0, spec.tracking_end, 0.4};
  out.payload = tracking;                                     // Omega_dHL of (11)
  out.uav = tracking;                                         // Omega_dHi of (12)
  out.separation_upper = {1.0, spec.separation_end, 0.1};     // Omega_Hij of (13)
  const double clearance = clearance_of(spec);
  const double room = survey.min_distance - clearance;  // what Omega_Wij may use
  if (!(room >= spec.separation_end)) {
    if (error) {
      *error = fmt::format(
          "the formation puts quadrotors {} and {} only {:.3f} m apart at t = {:.2f} s, which "
          "leaves {:.3f} m above the clearance {:.3g} m for the lower separation funnel, less than "
          "its final bound {} m; raise formation.spread, enlarge the payload or use fewer "
          "vehicles",
          survey.min_pair_i + 1, survey.min_pair_j + 1, survey.min_distance,
          survey.min_distance_time, room, clearance, spec.separation_end);
    }
    return false;
  }
  out.separation_lower = {std::min(1.0, room), spec.separation_end, 0.15};  // Omega_Wij of (13)
  return true;
}

std::optional<Scenario> generate_scenario(const TeamSpec& spec, std::string* error) {
  auto fail = [&](const std::string& msg) {
    if (error) *error = msg;
    return std::optional<Scenario>();
  };
  const int N = spec.num_uavs;
  if (N < 3) return fail(fmt::format("num_uavs: a team needs N >= 3 vehicles (got {})", N));
  if (spec.shape == TeamSpec::Shape::kBox) {
    if (!(spec.box_sides.minCoeff() > 0.0) || !spec.box_sides.allFinite())
      return fail("box_sides: every side must be > 0 m");
  } else {
    if (spec.prism_sides != 0 && spec.prism_sides < 3)
      return fail(fmt::format("prism_sides: a polygon needs >= 3 sides (got {})", spec.prism_sides));
    if (!(spec.prism_radius > 0.0) || !(spec.prism_height > 0.0))
      return fail("prism_radius, prism_height: must be > 0 m");
  }
  if (!(spec.payload_mass > 0.0) || !std::isfinite(spec.payload_mass))
    return fail("payload_mass: must be > 0 kg");

  Scenario s;
  s.name = fmt::format("team-{}", N);
  s.duration = spec.duration;
  s.model.payload.mass = spec.payload_mass;
  s.model.payload.inertia = spec.payload_inertia ? *spec.payload_inertia : solid_inertia(spec);
  const std::vector<Vec3> r = attachment_points(spec);
  s.model.quadrotors.resize(static_cast<size_t>(N));
  for (int i = 0; i < N; ++i) {
    QuadrotorModel& q = s.model.quadrotors[static_cast<size_t>(i)];
    q.mass = spec.uav_mass;
    q.inertia = spec.uav_inertia.asDiagonal();
    q.max_thrust = spec.max_thrust;
    q.cable_length = spec.cable_length;
    q.attachment = r[static_cast<size_t>(i)];
  }
  s.payload_shape = payload_shape(spec);
  s.reference.payload_position = spec.path;
  s.reference.payload_euler = spec.payload_euler;
  s.reference.uav_yaw = {spec.uav_yaw};
  s.reference.formation = spec.formation;
  s.controller = default_params(ControllerVariant::kCorrected, N);
  s.controller.variant = ControllerVariant::kCorrected;

  std::string err;
  if (!place_on_reference(s, spec.initial_offset, &err)) return fail(err);
  // Rounding noise below 1e-14 (e.g. 1e-17 in a symmetric team's cable directions) is set to
  // exactly 0, so the written scenario reads cleanly; nothing physical is that small.
  auto clean = [](Vec3& v) {
    for (int a = 0; a < 3; ++a) {
      if (std::fabs(v[a]) < 1e-14) v[a] = 0.0;
    }
  };
  InitialCondition& ic = s.initial;
  clean(ic.payload_position);
  clean(ic.payload_euler);
  clean(ic.payload_velocity);
  clean(ic.payload_angular_velocity);
  for (std::vector<Vec3>* list :
       {&ic.cable_direction, &ic.uav_euler, &ic.uav_velocity, &ic.uav_angular_velocity}) {
    for (Vec3& v : *list) clean(v);
  }
  FormationSurvey survey;
  if (!survey_formation(s, survey, &err)) return fail(err);
  if (!choose_funnels(spec, survey, s.constraints, &err)) return fail(err);
  if (survey.max_thrust_ratio > 0.8) {
    s.warnings.push_back(fmt::format(
        "holding the formation on its reference needs up to {:.0f} % of the thrust limit; "
        "little is left for feedback",
        100.0 * survey.max_thrust_ratio));
  }
  if (auto e = finalize_scenario(s)) return fail(e->key + ": " + e->message);
  return s;
}

void scale_payload_to_team(TeamSpec& spec) {
  if (spec.num_uavs <= 8) return;
  const double pi = 3.14159265358979323846;
  const double s = spec.formation.spread;
  const double lean = spec.cable_length * s / std::sqrt(1.0 + s * s);
  const double ring = 0.75 / std::sin(pi / spec.num_uavs);  // UAV ring radius, 1.5 m chords
  spec.shape = TeamSpec::Shape::kPrism;
  spec.prism_sides = 0;
  spec.prism_radius = std::max(spec.prism_radius, ring - lean);
  spec.payload_mass *= spec.num_uavs / 8.0;
}

}  // namespace cotrans
