# Section V of the paper ("Adaptive Cooperative Load Transportation by a Team of Quadrotors
# With Multiple Constraint Requirements"), exactly as printed,
# flown by the controller of Section IV exactly as printed. Units SI, z points down,
# ZYX Euler angles in rad. The format is described in docs/scenario.md.
#
# Not given by the paper and therefore not listed here (the defaults apply):
#   - the initial adaptive estimates (controller defaults, see docs/scenario.md);
#   - the duration: 40 s, the time axis of the paper's Figures 6-10;
#   - the obstacles' coordinates (drawing only; see the note at the end).
gravity: 9.81
duration: 40

payload:
  mass: 2.0                          # m_L [kg]
  inertia: [0.095, 0.14, 0.2388]     # J_L = diag(...) [kg m^2]; breaks the triangle
                                     # inequality J1 + J2 >= J3 (a warning, run as given)
  position: [0.6, 0.6, 4.5]          # p_L(0) [m], world frame
  euler: [-0.2, -0.2, 0.3]           # Theta_L(0) = (phi, theta, psi) [rad]
  # velocity and angular_velocity: zero (Section V)

quadrotor_defaults:                  # every vehicle, i = 1..4
  mass: 1.0                          # m_i [kg]
  inertia: [0.109, 0.103, 0.0625]    # J_i = diag(...) [kg m^2]
  max_thrust: 75                     # F_Mi [N]
  cable_length: 2.5                  # l_i [m]
  euler: [0, 0, 0.3]                 # Theta_i(0) [rad]

quadrotors:                          # attachment = r_i (payload frame, the paper's rho_i in
                                     # the initial-condition formula); cable_direction = e_i(0)
                                     # (world frame, UAV -> attachment point):
                                     # p_i(0) = p_L(0) + R(Theta_L(0)) r_i - l_i e_i(0)
  - attachment: [0.25, -0.2, -0.45]
    cable_direction: [0.2208, -0.2208, 0.95]
  - attachment: [-0.5, -0.4, -0.15]
    cable_direction: [-0.1407, 0.1407, 0.98]
  - attachment: [-0.5, 0.4, 0.15]
    cable_direction: [-0.1407, -0.1407, 0.98]
  - attachment: [0.5, 0.4, 0]
    cable_direction: [-0.1719, -0.1719, 0.97]

reference:
  payload_position: ["0.2*t - 0.35", "3.5*sin(0.15*t)", "-0.2*t + 0.01*sin(25*t) - 1.5"]
  payload_euler: ["0", "0", "0"]     # Theta_dL
  uav_yaw: "0"                       # psi_di, every vehicle
  formation: {rule: lookahead, phi: 0.35, lookahead: 2}   # varphi_i, varpi_dL,i [s]

constraints:                         # Omega(t) = (start - end) exp(-rate t) + end
  payload:          {start: 7.8, end: 0.2, rate: 0.4}     # Omega_dHL
  uav:              {start: 7.8, end: 0.2, rate: 0.4}     # Omega_dHi
  separation_upper: {start: 2.0, end: 0.1, rate: 0.1}     # Omega_Hij
  separation_lower: {start: 1.8, end: 0.1, rate: 0.15}    # Omega_Wij

controller:                          # Section IV names; Section V's values
  variant: printed
  K_1L: 3.55
  K_2L: 3.55
  K_3L: 2.35
  K_4L: 2.35
  K_ei: 3.15
  K_eij: 0.45
  K_2i: 3.15                         # Section V's K_vi
  K_3i: 0.75                         # Section V's K_Theta_i
  K_4i: 1.2                          # Section V's K_omega_i
  nu_i: 0.5                          # Section V's v_i
  eps_L: 0.1
  eps_i: 0.1
  n_delta1L: 0.25
  sigma_delta1L: 0.1
  n_rhoJL: 0.25
  sigma_rhoJL: 0.1
  n_zetaL: 0.25
  sigma_zetaL: 0.1
  n_delta2L: 0.25
  sigma_delta2L: 0.1
  n_deltai: 0.15
  sigma_deltai: 0.05
  n_rhomi: 0.1
  sigma_rhomi: 0.01
  n_rhoJi: 0.15
  sigma_rhoJi: 0.05
  n_zetai: 0.15
  sigma_zetai: 0.05

# Drawing only. The paper's Figure 5 shows two cylinders that the N-shaped path bends around
# but gives no coordinates: these are placed beside the path, on the inner side of its two
# bends (the path's extremes y = +-3.5 m at x = 1.74 m and x = 5.93 m), 2 m from it.
obstacles:
  - {center: [1.74, 1.5], radius: 0.5, z: [-10, 5]}
  - {center: [5.93, -1.5], radius: 0.5, z: [-10, 5]}
