# A test scenario with every disturbance on at once (the closed-loop tests of the disturbed
# world: finite, deterministic for a seed, no allocation per step, the resolved file round
# trip): scenarios/example-hover.yaml's team, holding its payload for 3 s in wind with
# turbulence and a gust, with drag, noisy, biased, delayed and held sensing, lagged,
# rate-limited and delayed actuators, a controller told wrong masses and lengths, a thrust
# loss and a cable break. Keys: docs/scenario.md.
gravity: 9.81
duration: 3

payload:
  mass: 2.0
  inertia: [0.1, 0.1, 0.15]
  position: [0, 0, 0]
  euler: [0, 0, 0]
  shape: {box: [1.0, 1.0, 0.2]}
  drag: {coefficient: 1.05}

quadrotor_defaults:
  mass: 1.0
  inertia: [0.0123, 0.0123, 0.0224]
  max_thrust: 40
  cable_length: 2.0
  cable_direction: [0, 0, 1]         # straight down from the UAV to its attachment point
  euler: [0, 0, 0]
  drag: [0.02, 0.02, 0.04]
  rotor_drag: 0.2

quadrotors:
  - attachment: [0.5, 0, 0]
  - attachment: [0, 0.5, 0]
  - attachment: [-0.5, 0, 0]
  - attachment: [0, -0.5, 0]

cables: {model: rigid}

simulation: {integrator: rk4, dt: 0.001}

reference:
  payload_position: ["0", "0", "0"]

controller:
  known: {payload_mass: 2.1, cable_length: [2.02, 2.0, 1.98, 2.0]}

environment:
  air_density: 1.2
  wind:
    mean: [2, "0.5*sin(t)", 0]
    turbulence: {wind_speed_6m: 3, altitude: 10}
    gusts:
      - {time: 1.0, amplitude: 1.5, duration: 0.5, direction: [0, 1, 0]}

sensing:
  payload:
    position: {sigma: 0.001, bias: [0.002, 0, 0], bias_walk: 0.0005}
    velocity: 0.002
    attitude: 0.0005
    angular_rate: 0.001
  vehicles:
    position: 0.001
    velocity: 0.002
    attitude: 0.0005
    angular_rate: {sigma: 0.001, bias_walk: 0.0005}
  cable_direction: 0.0005
  delay: 0.0015
  rate: 800

actuators:
  thrust_time_constant: 0.02
  torque_time_constant: [0.005, 0.005, 0.006, 0.005]
  thrust_rate_limit: 400
  computation_delay: 0.001

events:
  - {time: 1.5, kind: thrust_loss, uav: 1, fraction: 0.2}
  - {time: 2.2, kind: cable_break, uav: 3}

disturbance_seed: 7
