# Probe (docs/robustness.md, "A wide payload's swing"): the formation generator's large teams,
# N = 9 to 16 of its 1 kg vehicle, with a payload of 3 to 10 times a vehicle's mass on the
# generator's prism (its cables all of one inclination, so their lines meet in one point), in
# scenarios/paper-windy.yaml's world: a 0 to 4 m/s mean wind from any direction with its
# turbulence, its drag (the payload's faces x 1.05, the vehicles' 0.03 / 0.06 m^2 and rotor
# drag), its sensing errors, 10 ms late, and its payload and vehicle funnels (from 7.8 m, so
# that the start, before the steady-force estimates have taken the wind up, is inside them).
# 100 members.
#
#   cotrans sweep sweeps/probes/teams-windy-9-16.yaml --jobs 2
base: {init: {N: 4}}
count: 100
seed: 41
set:
  payload: {drag: {coefficient: 1.05}}
  quadrotor_defaults: {drag: [0.03, 0.03, 0.06], rotor_drag: 0.3}
  constraints: {payload: {start: 7.8, end: 0.2, rate: 0.4}, uav: {start: 7.8, end: 0.2, rate: 0.4}}
  environment: {wind: {mean: [3, 0, 0], turbulence: {wind_speed_6m: 3, altitude: 10}}}
  sensing:
    payload:  {position: 0.02, velocity: 0.05, attitude: 0.01, angular_rate: 0.02}
    vehicles: {position: 0.02, velocity: 0.05, attitude: 0.01, angular_rate: 0.02}
    delay: 0.010
factors:
  team.N:                  {integer: [9, 16]}
  team.payload_mass_ratio: {loguniform: [3, 10]}
  wind.speed:              {uniform: [0, 4]}
  wind.direction:          {uniform: [0, 360]}
