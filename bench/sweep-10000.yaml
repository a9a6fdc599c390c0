# The sweep engine's memory against the member count (docs/benchmarks.md, "Sweeps"): 10 000
# members of the short test scenario cut to 0.02 s, so the flights cost little and what is
# measured is the engine (draws, rows, members.csv, summary.json, sweep.html).
#
#   /usr/bin/time -f "%e s %U s %M KiB" cotrans sweep bench/sweep-10000.yaml --out /tmp/s10k --jobs 1 --quiet
base: ../scenarios/test-short.yaml
count: 10000
seed: 1
factors:
  duration:              {choice: [0.02]}
  payload.mass:          {uniform: [1.8, 2.2]}
  quadrotors[*].inertia: {scale: {loguniform: [0.5, 2]}}
