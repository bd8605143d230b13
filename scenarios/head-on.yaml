# Two groups of four start 10 m apart and head for each other's places.
# Stresses collision avoidance against oncoming robots of other layers
# and the link between the groups while they pass.
# The groups start 10 m apart, out of each other's range, so part of the
# team has no path to the leader at the start under any planner.
name: head-on
description: Two groups of four crossing head-on.
seed: 1
algorithm: adaptive
leader: 1
time:
  t_max: 40.0
  Ts: 0.5
  Tc: 0.5
  Tp: 2.0
robots:
  - {id: 1, start: [0.0, -1.8], goal: [10.0, -2.1]}
  - {id: 2, start: [0.0, -0.6], goal: [10.0, -0.8999999999999999]}
  - {id: 3, start: [0.0, 0.6], goal: [10.0, 0.3]}
  - {id: 4, start: [0.0, 1.8], goal: [10.0, 1.5]}
  - {id: 5, start: [10.0, -1.8], goal: [0.0, -1.5]}
  - {id: 6, start: [10.0, -0.6], goal: [0.0, -0.3]}
  - {id: 7, start: [10.0, 0.6], goal: [0.0, 0.8999999999999999]}
  - {id: 8, start: [10.0, 1.8], goal: [0.0, 2.1]}
