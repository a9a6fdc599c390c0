# Probe (docs/robustness.md, "Beyond the shipped sweeps"): the formation generator's teams of
# sweeps/teams.yaml with N = 3 to 10, flown with sensing errors (sigma 1 cm, 3 cm/s, 0.01 rad,
# 0.02 rad/s, 5 ms late), the payload's mass x0.8 to x1.2 unknown to the controller and the
# whole team starting up to 0.3 m off its reference. 200 members.
#
#   cotrans sweep sweeps/probes/teams-sensing.yaml --jobs 2
base: {init: {N: 4}}
count: 200
seed: 11
set:
  sensing: {payload: {position: 0.01, velocity: 0.03, attitude: 0.01, angular_rate: 0.02},
            vehicles: {position: 0.01, velocity: 0.03, attitude: 0.01, angular_rate: 0.02},
            delay: 0.005}
factors:
  team.N:                  {integer: [3, 10]}
  team.uav_mass:           {loguniform: [0.03, 5]}
  team.payload_mass_ratio: {loguniform: [0.2, 3]}
  team.cable_length:       {loguniform: [0.3, 4]}
  team.uav_inertia:        {scale: {loguniform: [0.1, 10]}}
  thrust_to_weight:        {uniform: [1.7, 4]}
  payload.mass:            {scale: {uniform: [0.8, 1.2]}}
  initial.offset:          {ball: 0.3}
