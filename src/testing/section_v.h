#pragma once
// Section V's team as the tests build it in code (not part of the library; the shipped
// scenario is scenarios/paper-printed.yaml): the numbers more than one test file uses.
// Header-only; any number of translation units may include it.
#include <Eigen/Core>

#include "cotrans/reference.h"
#include "cotrans/rotation.h"

namespace cotrans::testing {

/// Section V's attachment points r_1..r_4 [m], payload frame L, one column per UAV.
inline Eigen::Matrix3Xd section_v_r_i() {
  Eigen::Matrix3Xd r(3, 4);
  r << 0.25, -0.5, -0.5, 0.5,
       -0.2, -0.4, 0.4, 0.4,
       -0.45, -0.15, 0.15, 0.0;
  return r;
}

/// Section V's payload inertia J_L [kg m^2], payload frame L.
inline Mat3 section_v_J_L() { return Vec3(0.095, 0.14, 0.2388).asDiagonal(); }

/// Section V's formation geometry: four UAVs on 2.5 m cables at r_1..r_4, a 2 kg payload.
inline FormationGeometry section_v_geometry() {
  FormationGeometry g;
  const Eigen::Matrix3Xd r = section_v_r_i();
  for (int i = 0; i < 4; ++i) g.r_i.push_back(r.col(i));
  g.l_i = {2.5, 2.5, 2.5, 2.5};
  g.m_L = 2.0;
  g.g = 9.81;
  return g;
}

}  // namespace cotrans::testing
