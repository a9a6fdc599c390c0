# Probe (docs/robustness.md, "Beyond the shipped sweeps"): teams of N = 3-8 of the
# generator's 1 kg vehicle, payload-to-vehicle mass ratio 0.5 to 3, with the vehicles'
# inertias (x0.1 to x10), the payload's mass (x0.8 to x1.2) and inertia (x0.3 to x3) unknown
# to the controller and the team starting up to 0.9 m off its reference. 200 members.
#
#   cotrans sweep sweeps/probes/teams-uncertain-3-8.yaml --jobs 2
base: {init: {N: 4}}
count: 200
seed: 21
factors:
  team.N:                  {integer: [3, 8]}
  team.payload_mass_ratio: {loguniform: [0.5, 3]}
  team.uav_inertia:        {scale: {loguniform: [0.1, 10]}}
  payload.mass:            {scale: {uniform: [0.8, 1.2]}}
  payload.inertia:         {scale: {loguniform: [0.3, 3]}}
  initial.offset:          {ball: 0.9}
