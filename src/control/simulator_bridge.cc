// The bridge from the simulator's plant to the controller (cotrans/control/simulator_bridge.h).
#include "cotrans/control/simulator_bridge.h"

namespace cotrans {

ControllerModel known_parameters(const Model& model) {
  const int N = model.num_uavs();
  ControllerModel c;
  c.num_uavs = N;
  c.g = model.gravity;
  c.m_L = model.payload.mass;
  c.m_i.resize(N);
  c.l_i.resize(N);
  c.F_Mi.resize(N);
  c.r_i.resize(3, N);
  c.rotor_level = model.rotor_level();
  c.rotor_arm = Eigen::VectorXd::Zero(N);
  c.rotor_thrust_factor = Eigen::VectorXd::Zero(N);
  c.rotor_drag_factor = Eigen::VectorXd::Zero(N);
  for (int i = 0; i < N; ++i) {
    const QuadrotorModel& q = model.quadrotors[i];
    c.m_i[i] = q.mass;
    c.l_i[i] = q.cable_length;
    c.F_Mi[i] = q.max_thrust;
    c.r_i.col(i) = q.attachment;
    if (q.rotor) {
      c.rotor_arm[i] = q.rotor->arm_length;
      c.rotor_thrust_factor[i] = q.rotor->thrust_factor;
      c.rotor_drag_factor[i] = q.rotor->drag_factor;
    }
  }
  return c;
}

void measure(const Model& model, const State& state, Measurement& out) {
  const int N = model.num_uavs();
  out.t = state.t;
  const BodyView L = body(state.x, 0);
  const Mat3 R_WL = L.R();
  out.p_L = L.p;
  out.v_L = L.v;
  out.Theta_L = euler_from_rotation(R_WL);
  out.w_L = L.w;
  for (int i = 0; i < N; ++i) {
    const BodyView B = body(state.x, i + 1);
    out.p_i.col(i) = B.p;
    out.v_i.col(i) = B.v;
    out.Theta_i.col(i) = euler_from_rotation(B.R());
    out.w_i.col(i) = B.w;
    const Vec3 a_i = L.p + R_WL * model.quadrotors[i].attachment;  // attachment point, world
    const Vec3 c = a_i - B.p;
    const double n = c.norm();
    out.n_i.col(i) = n > 0.0 ? Vec3(c / n) : Vec3(Vec3::UnitZ());
  }
}

ControllerModel known_parameters(const Model& model, const KnownModel& told) {
  ControllerModel c = known_parameters(model);
  auto told_value = [](const std::vector<double>& v, int i, double plant) {
    return v.empty() ? plant : v[v.size() == 1 ? 0 : static_cast<std::size_t>(i)];
  };
  if (told.payload_mass) c.m_L = *told.payload_mass;
  for (int i = 0; i < c.num_uavs; ++i) {
    c.m_i[i] = told_value(told.mass, i, c.m_i[i]);
    c.l_i[i] = told_value(told.cable_length, i, c.l_i[i]);
    c.F_Mi[i] = told_value(told.max_thrust, i, c.F_Mi[i]);
    if (!told.attachment.empty()) c.r_i.col(i) = told.attachment[static_cast<std::size_t>(i)];
  }
  return c;
}

}  // namespace cotrans
