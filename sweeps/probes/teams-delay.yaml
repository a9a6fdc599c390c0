# Probe (docs/robustness.md, "An attitude loop too fast for its sensing delay"): the
# generator's teams with N = 3 to 16 and thrust-to-weight 1.2 to 2 (below sweeps/teams.yaml's),
# sensing errors (sigma 1 cm, 3 cm/s, 0.01 rad, 0.02 rad/s) 10 ms late, and the team starting
# up to 0.5 m off its reference. 200 members.
#
#   cotrans sweep sweeps/probes/teams-delay.yaml --jobs 2
base: {init: {N: 4}}
count: 200
seed: 31
set:
  sensing: {payload: {position: 0.01, velocity: 0.03, attitude: 0.01, angular_rate: 0.02},
            vehicles: {position: 0.01, velocity: 0.03, attitude: 0.01, angular_rate: 0.02},
            delay: 0.01}
factors:
  team.N:                  {integer: [3, 16]}
  team.uav_mass:           {loguniform: [0.03, 5]}
  team.payload_mass_ratio: {loguniform: [0.2, 3]}
  team.cable_length:       {loguniform: [0.3, 4]}
  team.uav_inertia:        {scale: {loguniform: [0.1, 10]}}
  thrust_to_weight:        {uniform: [1.2, 2]}
  initial.offset:          {ball: 0.5}
