# Section V of the paper ("Adaptive Cooperative Load Transportation by a Team of Quadrotors
# With Multiple Constraint Requirements"): its payload, team, path, funnels and initial
# state, flown by the corrected design (docs/paper-notes.md, "Corrected design") with the balanced
# formation. This is what `cotrans run` runs with no arguments (built into the binary).
# scenarios/paper-printed.yaml is the same flight exactly as printed. Units SI, z points down,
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
  # The balanced formation: cable directions from the allocation of the reference
  # wrench plus an internal force spreading the cables (docs/paper-notes.md), built from the
  # path low-passed at 2 rad/s so that the 0.01 sin(25 t) term does not swing the cables.
  formation: {rule: balanced, spread: 0.3, filter_bandwidth: 2, filter_order: 4}

constraints:                         # Omega(t) = (start - end) exp(-rate t) + end
  payload:          {start: 7.8, end: 0.2, rate: 0.4}     # Omega_dHL
  uav:              {start: 7.8, end: 0.2, rate: 0.4}     # Omega_dHi
  separation_upper: {start: 2.0, end: 0.1, rate: 0.1}     # Omega_Hij
  separation_lower: {start: 1.8, end: 0.1, rate: 0.15}    # Omega_Wij

controller:
  variant: corrected                 # every gain at the corrected variant's defaults
                                     # (docs/scenario.md, docs/paper-notes.md)

# Drawing only. The paper's Figure 5 shows two cylinders that the N-shaped path bends around
# but gives no coordinates: these are placed beside the path, on the inner side of its two
# bends (the path's extremes y = +-3.5 m at x = 1.74 m and x = 5.93 m), 2 m from it.
obstacles:
  - {center: [1.74, 1.5], radius: 0.5, z: [-10, 5]}
  - {center: [5.93, -1.5], radius: 0.5, z: [-10, 5]}
