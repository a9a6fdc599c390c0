#include "cotrans/model.h"

#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

namespace cotrans {

bool Model::rotor_level() const {
  if (quadrotors.empty()) return false;
  for (const auto& q : quadrotors)
    if (!q.rotor) return false;
  return true;
}

bool Model::has_drag() const {
  if (payload.drag_area != Vec3::Zero()) return true;
  for (const auto& q : quadrotors)
    if (q.drag_area != Vec3::Zero() || q.rotor_drag != 0.0) return true;
  return false;
}

namespace {
std::string check_inertia(const Mat3& J, const std::string& who) {
  if (!J.allFinite()) return who + " inertia has a non-finite entry";
  if ((J - J.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + J.cwiseAbs().maxCoeff()))
    return who + " inertia is not symmetric";
  Eigen::SelfAdjointEigenSolver<Mat3> es(J);
  if (es.eigenvalues().minCoeff() <= 0.0) return who + " inertia is not positive definite";
  return {};
}
}  // namespace

std::string validate(const Model& m) {
  if (!(std::isfinite(m.gravity) && m.gravity >= 0.0)) return "gravity must be finite and >= 0";
  if (m.num_uavs() < 3) return "at least 3 quadrotors are needed (N >= 3, Assumption 4)";
  if (!(m.payload.mass > 0.0 && std::isfinite(m.payload.mass))) return "payload mass must be > 0";
  if (auto e = check_inertia(m.payload.inertia, "payload"); !e.empty()) return e;
  for (int i = 0; i < m.num_uavs(); ++i) {
    const auto& q = m.quadrotors[i];
    const std::string who = "quadrotor " + std::to_string(i + 1);
    if (!(q.mass > 0.0 && std::isfinite(q.mass))) return who + " mass must be > 0";
    if (auto e = check_inertia(q.inertia, who); !e.empty()) return e;
    if (!(q.max_thrust > 0.0 && std::isfinite(q.max_thrust))) return who + " max_thrust must be > 0";
    if (!(q.cable_length > 0.0 && std::isfinite(q.cable_length)))
      return who + " cable_length must be > 0";
    if (!q.attachment.allFinite()) return who + " attachment must be finite";
  }
  if (!(std::isfinite(m.air_density) && m.air_density > 0.0)) return "air density must be > 0";
  if (!(m.payload.drag_area.allFinite() && m.payload.drag_area.minCoeff() >= 0.0))
    return "payload drag areas C_d A must be finite and >= 0";
  for (int i = 0; i < m.num_uavs(); ++i) {
    const auto& q = m.quadrotors[i];
    if (!(q.drag_area.allFinite() && q.drag_area.minCoeff() >= 0.0))
      return "quadrotor " + std::to_string(i + 1) + " drag areas C_d A must be finite and >= 0";
    if (!(std::isfinite(q.rotor_drag) && q.rotor_drag >= 0.0))
      return "quadrotor " + std::to_string(i + 1) + " rotor_drag must be finite and >= 0";
  }
  if (m.cables.kind == CableKind::kElastic && !(m.cables.stiffness > 0.0))
    return "cable stiffness must be > 0";
  return {};
}

}  // namespace cotrans
