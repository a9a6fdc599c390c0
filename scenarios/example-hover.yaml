# A small team at rest: four 1 kg quadrotors hold a 2 kg payload on vertical 2 m cables.
# Replay it with the shipped inputs (the hover thrusts, then a step up at t = 1 s):
#   cotrans replay scenarios/example-hover.yaml \
#     --inputs scenarios/example-hover-inputs.csv --out out/example-hover/states.csv
# Hover: each vehicle carries itself and a quarter of the payload,
#   F_i = (m_i + m_L / 4) g = 1.5 * 9.81 = 14.715 N, tau_i = 0, T_i = m_L g / 4 = 4.905 N.
# Units SI, z points down (the UAVs sit 2 m above the payload at z = -2).
gravity: 9.81
duration: 5

payload:
  mass: 2.0
  inertia: [0.1, 0.1, 0.15]
  position: [0, 0, 0]
  euler: [0, 0, 0]
  shape: {box: [1.0, 1.0, 0.2]}

quadrotor_defaults:
  mass: 1.0
  inertia: [0.0123, 0.0123, 0.0224]
  max_thrust: 40
  cable_length: 2.0
  cable_direction: [0, 0, 1]         # straight down from the UAV to its attachment point
  euler: [0, 0, 0]

quadrotors:
  - attachment: [0.5, 0, 0]
  - attachment: [0, 0.5, 0]
  - attachment: [-0.5, 0, 0]
  - attachment: [0, -0.5, 0]

cables: {model: rigid}

simulation: {integrator: rk4, dt: 0.001}

reference:
  payload_position: ["0", "0", "0"]
