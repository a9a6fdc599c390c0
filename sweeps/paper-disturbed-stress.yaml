# The stress curve beyond sweeps/paper-disturbed.yaml: Section V (the corrected design) in
# scenarios/paper-windy.yaml with its mean wind, turbulence, sensing errors and sensing delay
# all drawn per member, well past realistic sensing (noise x3, 30 ms old). 1000 members.
#
#   mean wind        0 ... 8 m/s, blowing towards a direction uniform in the horizontal plane
#   turbulence       W20 x0 ... x5 of paper-windy's 3 m/s, so sigma_u, sigma_v, sigma_w x0 ... x5
#                    of its (0.57, 0.57, 0.30) m/s: from still air to MIL-F-8785C "moderate"
#                    (W20 = 15.4 m/s: sigma_u 2.9 m/s at 10 m); drawn apart from the mean
#   sensing errors   every sigma of paper-windy x0 ... x3 (positions 0 ... 6 cm, velocities
#                    0 ... 15 cm/s, attitudes 0 ... 0.03 rad, body rates 0 ... 0.06 rad/s)
#   sensing delay    0 ... 30 ms
#   disturbance_seed drawn per member (the turbulence and noise streams)
#
# The controller is not told anything about the disturbances.
#
#   cotrans sweep sweeps/paper-disturbed-stress.yaml  (results: out/sweeps/paper-disturbed-stress/)
#
# The format is described in docs/sweep.md; the results are discussed in docs/robustness.md.
base: ../scenarios/paper-windy.yaml
count: 1000
seed: 1
factors:
  wind.speed:     {uniform: [0, 8]}        # horizontal mean wind [m/s]
  wind.direction: {uniform: [0, 360]}      # towards, from world x to y [deg]
  environment.wind.turbulence.wind_speed_6m: {scale: {uniform: [0, 5]}}  # W20, sigma with it
  noise_scale:    {uniform: [0, 3]}        # every sensing sigma (and bias) multiplied
  sensing.delay:  {uniform: [0, 0.030]}    # [s]
