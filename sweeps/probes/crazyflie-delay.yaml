# Probe (docs/robustness.md, "C10 in place of C6's gradient"): teams of N = 3 to 8 vehicles
# of a Crazyflie 2's mass and inertia (30 g; 1.4e-5, 1.4e-5, 2.2e-5 kg m^2, not the
# generator's, and unknown to the controller, whose mass-only prior is 3.2 x its smallest
# moment), payload-to-vehicle mass ratio 0.3 to 1, cables 0.3 to 1 m, thrust-to-weight 1.7
# to 2.5, sensing errors (sigma 1 cm, 3 cm/s, 0.01 rad, 0.02 rad/s) 10 ms late and the team
# starting up to 0.2 m off its reference. 100 members.
#
#   cotrans sweep sweeps/probes/crazyflie-delay.yaml --jobs 2
base: {init: {N: 4}}
count: 100
seed: 41
set:
  sensing: {payload: {position: 0.01, velocity: 0.03, attitude: 0.01, angular_rate: 0.02},
            vehicles: {position: 0.01, velocity: 0.03, attitude: 0.01, angular_rate: 0.02},
            delay: 0.01}
factors:
  team.N:                  {integer: [3, 8]}
  team.uav_mass:           {choice: [0.03]}
  team.uav_inertia:        {choice: [[1.4e-5, 1.4e-5, 2.2e-5]]}
  team.payload_mass_ratio: {loguniform: [0.3, 1]}
  team.cable_length:       {loguniform: [0.3, 1]}
  thrust_to_weight:        {uniform: [1.7, 2.5]}
  initial.offset:          {ball: 0.2}
