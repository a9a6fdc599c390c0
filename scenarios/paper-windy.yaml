# Section V (scenarios/paper.yaml, the corrected design) flown in the world instead of the
# paper's still air with perfect sensing: a 3 m/s mean wind along world x with Dryden
# turbulence of the same wind (MIL-F-8785C low-altitude rules for W20 = 3 m/s at 10 m:
# sigma_u = sigma_v = 0.57 m/s, sigma_w = 0.30 m/s, about 19 % of the mean), drag on the
# payload (a 1.0 x 0.8 x 0.6 m box, C_d 1.05) and on the vehicles (C_d A 0.03 / 0.03 /
# 0.06 m^2, rotor drag 0.3 N s/m), and realistic sensing: positions sigma 2 cm, velocities
# 5 cm/s, attitudes 0.01 rad, body rates 0.02 rad/s, payload and vehicles alike, all 10 ms
# old. The random streams come from disturbance_seed (default 0). Everything else is
# paper.yaml exactly but the formation: spread 1.2 instead of 0.3, drawn from the horizontal
# internal forces (internal_force: horizontal). Cables spread wider hold the payload stiffer
# against gusts; a horizontal internal force moves no weight between the cables, so the
# leaning formation (C14) cannot take Section V's lowest cable to the horizontal, which
# stopped 36 of paper-disturbed's 1000 members with spread 0.6 and the projected internal
# force (docs/robustness.md, "A spread that moves no weight"). The payload's velocity gain
# K_2L is twice the default (the controller section). Keys: docs/scenario.md
# (environment, sensing, formation);
# its verdict: docs/robustness.md.
#
gravity: 9.81
duration: 40

payload:
  mass: 2.0                          # m_L [kg]
  inertia: [0.095, 0.14, 0.2388]     # J_L = diag(...) [kg m^2]; breaks the triangle
                                     # inequality J1 + J2 >= J3 (a warning, run as given)
  position: [0.6, 0.6, 4.5]          # p_L(0) [m], world frame
  euler: [-0.2, -0.2, 0.3]           # Theta_L(0) = (phi, theta, psi) [rad]
  # velocity and angular_velocity: zero (Section V)
  shape: {box: [1.0, 0.8, 0.6]}      # drawing, and the drag areas below (not in the paper)
  drag: {coefficient: 1.05}          # C_d A = 1.05 x each face [m^2]

quadrotor_defaults:                  # every vehicle, i = 1..4
  mass: 1.0                          # m_i [kg]
  inertia: [0.109, 0.103, 0.0625]    # J_i = diag(...) [kg m^2]
  max_thrust: 75                     # F_Mi [N]
  cable_length: 2.5                  # l_i [m]
  euler: [0, 0, 0.3]                 # Theta_i(0) [rad]
  drag: [0.03, 0.03, 0.06]           # C_d A per body axis [m^2] (not in the paper)
  rotor_drag: 0.3                    # linear rotor drag k_d [N s/m]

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
  # The balanced formation: cable directions from the allocation of the reference
  # wrench plus an internal force spreading the cables (docs/paper-notes.md), built from the
  # path low-passed at 2 rad/s so that the 0.01 sin(25 t) term does not swing the cables.
  # Spread 1.2, horizontal internal force, for wind (paper.yaml: 0.3, projected): see the
  # header.
  formation: {rule: balanced, spread: 1.2, internal_force: horizontal, filter_bandwidth: 2,
              filter_order: 4}

constraints:                         # Omega(t) = (start - end) exp(-rate t) + end
  payload:          {start: 7.8, end: 0.2, rate: 0.4}     # Omega_dHL
  uav:              {start: 7.8, end: 0.2, rate: 0.4}     # Omega_dHi
  separation_upper: {start: 2.0, end: 0.1, rate: 0.1}     # Omega_Hij
  separation_lower: {start: 1.8, end: 0.1, rate: 0.15}    # Omega_Wij

controller:
  variant: corrected                 # every other gain at the corrected variant's defaults
                                     # (docs/scenario.md, docs/paper-notes.md)
  K_2L: 12                           # 6 m_L: the payload's velocity loop at the vehicles'
                                     # rate K_2i = 6 1/s instead of the default 3 m_L, to
                                     # reject gusts; it needs the tension margin of this
                                     # file's spread (with Section V's spread 0.3 a cable
                                     # goes slack in the start): docs/robustness.md

# Drawing only. The paper's Figure 5 shows two cylinders that the N-shaped path bends around
# but gives no coordinates: these are placed beside the path, on the inner side of its two
# bends (the path's extremes y = +-3.5 m at x = 1.74 m and x = 5.93 m), 2 m from it.
obstacles:
  - {center: [1.74, 1.5], radius: 0.5, z: [-10, 5]}
  - {center: [5.93, -1.5], radius: 0.5, z: [-10, 5]}

sensing:
  payload:  {position: 0.02, velocity: 0.05, attitude: 0.01, angular_rate: 0.02}
  vehicles: {position: 0.02, velocity: 0.05, attitude: 0.01, angular_rate: 0.02}
  delay: 0.010

environment:
  wind:
    mean: [3, 0, 0]                  # [m/s], world frame (z down): towards +x
    turbulence: {wind_speed_6m: 3, altitude: 10}
