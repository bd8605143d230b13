# The 16-robot scenario with its leader at the end of the column (robot 1, as
# shipped) or mid-column (robot 8), under uniform 1-20 ms delays, 4 seeds
# (docs/faults.md).
base: ../paper-16-robots.yaml
seeds: 4
grid:
  leader: [1, 8]
  radio.delay: [{model: uniform, low: 0.001, high: 0.02}]
