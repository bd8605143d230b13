# Faults on the paper's 16-robot scenario under adaptive planning (docs/make_faults.py
# turns the results into the fault table of docs/faults.md). Delays are uniform 1-20 ms
# in every case so the seeds differ.
base: ../paper-16-robots.yaml
seeds: 5
grid:
  algorithm: [adaptive]
  radio.delay: [{model: uniform, low: 0.001, high: 0.02}]
cases:
  - {radio.loss: 0.0}
  - {radio.loss: 0.05}
  - {radio.loss: 0.1}
  - {radio.loss: 0.2}
  - {radio.loss: 0.3}
  - {radio.loss: 0.5}
  - {radio.burst: {p_bad: 0.05, p_good: 0.25}}
  - {radio.loss: 0.1, planner.plan_copies: 3}
  - {radio.loss: 0.2, planner.plan_copies: 3}
  - {radio.jitter: {model: exponential, mean: 0.02}}
  - {events: [{t: 4.0, fail: 14}]}
  - {events: [{t: 4.0, fail: 6}]}
  - {events: [{t: 4.0, fail: 1}]}
