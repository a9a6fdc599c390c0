# Random teams from the formation generator (`cotrans init`): N = 3 to 16 vehicles from
# Crazyflie size (30 g) to heavy lift (5 kg), payload-to-vehicle mass ratios 0.2 to 3, cables
# 0.3 to 4 m, thrust-to-weight 1.7 to 4, vehicle inertias x0.1 to x10 of the generator's
# (which scales Section V's 1 kg vehicle by (m_i / 1 kg)^2, docs/sweep.md). Everything
# else is what `cotrans init N` writes: the corrected design with its default gains, the
# balanced formation, funnels chosen for the team, the team starting on its reference.
# 1000 members.
#
#   cotrans sweep sweeps/teams.yaml      (results: out/sweeps/teams/)
#
# The format is described in docs/sweep.md; the results are discussed in docs/robustness.md.
base: {init: {N: 4}}
count: 1000
seed: 1
factors:
  team.N:                  {integer: [3, 16]}
  team.uav_mass:           {loguniform: [0.03, 5]}          # m_i [kg]
  team.payload_mass_ratio: {loguniform: [0.2, 3]}           # m_L / m_i
  team.cable_length:       {loguniform: [0.3, 4]}           # l_i [m]
  team.uav_inertia:        {scale: {loguniform: [0.1, 10]}} # J_i / the generator's
  thrust_to_weight:        {uniform: [1.7, 4]}              # F_Mi / ((m_i + m_L / N) g)
