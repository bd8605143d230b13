# The planner's optional courtesy term (planner.courtesy_weight) against the
# paper's pure Algorithm 3 on scenario 1 under crashes during the crossing and
# under loss, with uniform 1-20 ms delays (docs/model.md, The problem P_n).
base: ../paper-4-robots.yaml
seeds: 3
grid:
  planner.courtesy_weight: [0.0, 10.0]
  radio.delay: [{model: uniform, low: 0.001, high: 0.02}]
cases:
  - {events: [{t: 2.5, fail: 1}]}
  - {events: [{t: 3.0, fail: 1}]}
  - {events: [{t: 3.5, fail: 1}]}
  - {events: [{t: 4.0, fail: 1}]}
  - {events: [{t: 3.0, fail: 2}]}
  - {events: [{t: 3.0, fail: 4}]}
  - {radio.loss: 0.0}
  - {radio.loss: 0.2}
