# Five robots 2.5 m apart in a line; the two ends must trade places by
# passing the whole chain. Stresses the routing (the tree re-forms as the
# ends pass) and collision avoidance in a corridor of robots.
# Robot 2 sits exactly on robot 1's line, which gives the solver no gradient
# to either side: the planner's sidestep starts are what get them past
# (docs/model.md). Compare the algorithms with `manet-sim compare`.
name: chain-swap
description: A chain of five robots whose two ends swap places.
seed: 1
algorithm: adaptive
leader: 3
time:
  t_max: 40.0
  Ts: 0.5
  Tc: 0.5
  Tp: 2.0
robots:
  - {id: 1, start: [0.0, 0.0], goal: [10.0, 0.0]}
  - {id: 2, start: [2.5, 0.0], goal: [2.5, 0.0]}
  - {id: 3, start: [5.0, 0.0], goal: [5.0, 0.0]}
  - {id: 4, start: [7.5, 0.0], goal: [7.5, 0.0]}
  - {id: 5, start: [10.0, 0.0], goal: [0.0, 0.0]}
