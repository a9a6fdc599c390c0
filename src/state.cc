#include "cotrans/state.h"

namespace cotrans {

State::State(int num_uavs)
    : x(Eigen::VectorXd::Zero(kBodyStateSize * (num_uavs + 1))), taut(num_uavs, 1) {
  for (int k = 0; k <= num_uavs; ++k) x[kBodyStateSize * k + 6] = 1.0;  // identity attitude
}

BodyView body(const Eigen::VectorXd& x, int k) {
  const double* b = x.data() + kBodyStateSize * k;
  return BodyView{Eigen::Map<const Vec3>(b), Eigen::Map<const Vec3>(b + 3),
                  Eigen::Map<const Vec3>(b + 10), Eigen::Map<const Eigen::Vector4d>(b + 6)};
}

void set_body(Eigen::VectorXd& x, int k, const Vec3& p, const Vec3& v, const Quat& q,
              const Vec3& w_body) {
  const int o = kBodyStateSize * k;
  x.segment<3>(o) = p;
  x.segment<3>(o + 3) = v;
  x.segment<4>(o + 6) << q.w(), q.x(), q.y(), q.z();
  x.segment<3>(o + 10) = w_body;
}

void normalize_quaternions(Eigen::VectorXd& x) {
  const int bodies = static_cast<int>(x.size()) / kBodyStateSize;
  for (int k = 0; k < bodies; ++k) {
    auto q = x.segment<4>(kBodyStateSize * k + 6);
    const double n = q.norm();
    if (n > 0.0) q *= 1.0 / n;  // one division per body
  }
}

State make_initial_state(const Model& model, const InitialCondition& ic) {
  const int N = model.num_uavs();
  State s(N);
  const Quat q_L = quaternion_from_euler(ic.payload_euler);
  const Mat3 R_WL = q_L.toRotationMatrix();
  set_body(s.x, 0, ic.payload_position, ic.payload_velocity, q_L, ic.payload_angular_velocity);
  for (int i = 0; i < N; ++i) {
    const auto& quad = model.quadrotors[i];
    const Vec3 e_i = ic.cable_direction.at(i).normalized();
    const Vec3 p_i = ic.payload_position + R_WL * quad.attachment - quad.cable_length * e_i;
    const Vec3 v_i = i < static_cast<int>(ic.uav_velocity.size()) ? ic.uav_velocity[i] : Vec3::Zero();
    const Vec3 w_i = i < static_cast<int>(ic.uav_angular_velocity.size())
                         ? ic.uav_angular_velocity[i] : Vec3::Zero();
    const Vec3 eul = i < static_cast<int>(ic.uav_euler.size()) ? ic.uav_euler[i] : Vec3::Zero();
    set_body(s.x, i + 1, p_i, v_i, quaternion_from_euler(eul), w_i);
  }
  return s;
}

}  // namespace cotrans
