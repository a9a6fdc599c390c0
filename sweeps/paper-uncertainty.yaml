# Section V (scenarios/paper.yaml, the corrected design) under model uncertainty: every mass
# off by up to +-20 %, every inertia (payload and vehicles) off by x0.1 to x10, and the whole
# team starting up to 1 m from Section V's initial position. The controller is not told: its
# initial estimates (rho_hat_mi0, rho_hat_JL0, ...) and its nominal values stay those of
# Section V, so each factor changes the plant only. 1000 members.
#
#   cotrans sweep sweeps/paper-uncertainty.yaml      (results: out/sweeps/paper-uncertainty/)
#
# The format is described in docs/sweep.md; the results are discussed in docs/robustness.md.
base: {builtin: paper}
count: 1000
seed: 1
factors:
  payload.mass:          {scale: {uniform: [0.8, 1.2]}}     # m_L, Section V: 2 kg
  quadrotors[0].mass:    {scale: {uniform: [0.8, 1.2]}}     # m_i, Section V: 1 kg each
  quadrotors[1].mass:    {scale: {uniform: [0.8, 1.2]}}
  quadrotors[2].mass:    {scale: {uniform: [0.8, 1.2]}}
  quadrotors[3].mass:    {scale: {uniform: [0.8, 1.2]}}
  payload.inertia:       {scale: {loguniform: [0.1, 10]}}   # J_L
  quadrotors[0].inertia: {scale: {loguniform: [0.1, 10]}}   # J_i
  quadrotors[1].inertia: {scale: {loguniform: [0.1, 10]}}
  quadrotors[2].inertia: {scale: {loguniform: [0.1, 10]}}
  quadrotors[3].inertia: {scale: {loguniform: [0.1, 10]}}
  initial.offset:        {ball: 1.0}                        # uniform in a 1 m ball [m]
