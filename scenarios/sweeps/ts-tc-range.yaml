# Routing period Ts, planning period Tc and radio range on the paper's
# scenario 1, for collision-only (A1) and adaptive (A3) planning, 5 seeds.
# Delays are uniform 1-20 ms here (set below), so the seeds differ.
# Run: manet-sim sweep scenarios/sweeps/ts-tc-range.yaml --plot
base: ../paper-4-robots.yaml
seeds: 5
cases:
  - radio.delay: {model: uniform, low: 0.001, high: 0.02}
grid:
  time.Ts: [0.25, 0.5, 1.0]
  time.Tc: [0.25, 0.5, 1.0]
  robot_defaults.comm_range: [2.5, 3.0, 3.5]
  algorithm: [collision-only, adaptive]
