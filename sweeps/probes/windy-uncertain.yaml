# Probe (docs/robustness.md, "Beyond the shipped sweeps"): scenarios/paper-windy.yaml in a
# 0 to 4 m/s wind from any direction with the payload's mass (x0.8 to x1.2) and inertia
# (x0.5 to x2) and the vehicles' inertias (x0.3 to x3) unknown to the controller, the team
# starting up to 0.5 m off its reference. 100 members.
#
#   cotrans sweep sweeps/probes/windy-uncertain.yaml --jobs 2
base: ../../scenarios/paper-windy.yaml
count: 100
seed: 5
factors:
  payload.mass:          {scale: {uniform: [0.8, 1.2]}}
  quadrotors[*].inertia: {scale: {loguniform: [0.3, 3]}}
  payload.inertia:       {scale: {loguniform: [0.5, 2]}}
  initial.offset:        {ball: 0.5}
  wind.speed:            {uniform: [0, 4]}
  wind.direction:        {uniform: [0, 360]}
