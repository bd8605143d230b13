# Faults on the paper's scenario 1 under adaptive planning (docs/make_faults.py
# turns the results into the fault table of docs/faults.md). Delays are uniform 1-20 ms
# in every case so the seeds differ.
base: ../paper-4-robots.yaml
seeds: 3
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
  - {radio.jitter: {model: exponential, mean: 0.02}}
  - {events: [{t: 3.0, fail: 4}]}
  - {events: [{t: 3.0, fail: 2}]}
  - {events: [{t: 3.0, fail: 1}]}
