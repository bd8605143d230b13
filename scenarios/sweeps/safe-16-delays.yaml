# Issue 13's connectivity check: the 16-robot scenario, adaptive with the
# safe planner, 10 seeds of uniform 1-20 ms delays. The figures are in
# docs/safety-results.md (benchmarks/safety.py runs this sweep).
base: ../paper-16-robots.yaml
seeds: 10
grid:
  radio.delay: [{model: uniform, low: 0.001, high: 0.02}]
