# Section V (the corrected design) in wind with realistic sensing: scenarios/paper-windy.yaml
# (its drag, its sensing errors and their 10 ms delay, as given there) under a mean wind of
# any speed up to 10 m/s and any horizontal direction, with Dryden turbulence up to that of a
# 6 m/s wind. 1000 members. The success rate is read against the mean wind speed
# (summary.json by_factor): the target range is up to 6 m/s, the rest is the curve beyond.
#
#   mean wind        0 ... 10 m/s, blowing towards a direction uniform in the horizontal plane
#   turbulence       W20 x0 ... x2 of paper-windy's 3 m/s (sigma_u, sigma_v up to 1.14 m/s,
#                    sigma_w up to 0.60 m/s: paper-windy's rule for a 6 m/s wind), drawn apart
#                    from the mean
#   disturbance_seed drawn per member (the turbulence and noise streams)
#
# The controller is not told anything about the disturbances. Sensing beyond paper-windy's
# (more noise, longer delay) is the stress sweep, sweeps/paper-disturbed-stress.yaml.
#
#   cotrans sweep sweeps/paper-disturbed.yaml      (results: out/sweeps/paper-disturbed/)
#
# The format is described in docs/sweep.md; the results are discussed in docs/robustness.md.
base: ../scenarios/paper-windy.yaml
count: 1000
seed: 1
factors:
  wind.speed:     {uniform: [0, 10]}       # horizontal mean wind [m/s]
  wind.direction: {uniform: [0, 360]}      # towards, from world x to y [deg]
  environment.wind.turbulence.wind_speed_6m: {scale: {uniform: [0, 2]}}  # W20, sigma with it
