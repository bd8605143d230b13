# 32 robots in a 4 x 8 block move 10 m to the right while neighbouring
# rows swap places. Stresses scale: many conflict sets, many messages.
# Adaptive planning is the slow one here (crowded conflict sets); compare
# the algorithms with `manet-sim compare`.
name: team-32
description: A team of 32 moving 10 m while rows swap in pairs.
seed: 1
algorithm: adaptive
leader: 14
time:
  t_max: 40.0
  Ts: 0.5
  Tc: 0.5
  Tp: 2.0
robots:
  - {id: 1, start: [0.0, -5.25], goal: [10.0, -3.75]}
  - {id: 2, start: [1.5, -5.25], goal: [11.5, -3.75]}
  - {id: 3, start: [3.0, -5.25], goal: [13.0, -3.75]}
  - {id: 4, start: [4.5, -5.25], goal: [14.5, -3.75]}
  - {id: 5, start: [0.0, -3.75], goal: [10.0, -5.25]}
  - {id: 6, start: [1.5, -3.75], goal: [11.5, -5.25]}
  - {id: 7, start: [3.0, -3.75], goal: [13.0, -5.25]}
  - {id: 8, start: [4.5, -3.75], goal: [14.5, -5.25]}
  - {id: 9, start: [0.0, -2.25], goal: [10.0, -0.75]}
  - {id: 10, start: [1.5, -2.25], goal: [11.5, -0.75]}
  - {id: 11, start: [3.0, -2.25], goal: [13.0, -0.75]}
  - {id: 12, start: [4.5, -2.25], goal: [14.5, -0.75]}
  - {id: 13, start: [0.0, -0.75], goal: [10.0, -2.25]}
  - {id: 14, start: [1.5, -0.75], goal: [11.5, -2.25]}
  - {id: 15, start: [3.0, -0.75], goal: [13.0, -2.25]}
  - {id: 16, start: [4.5, -0.75], goal: [14.5, -2.25]}
  - {id: 17, start: [0.0, 0.75], goal: [10.0, 2.25]}
  - {id: 18, start: [1.5, 0.75], goal: [11.5, 2.25]}
  - {id: 19, start: [3.0, 0.75], goal: [13.0, 2.25]}
  - {id: 20, start: [4.5, 0.75], goal: [14.5, 2.25]}
  - {id: 21, start: [0.0, 2.25], goal: [10.0, 0.75]}
  - {id: 22, start: [1.5, 2.25], goal: [11.5, 0.75]}
  - {id: 23, start: [3.0, 2.25], goal: [13.0, 0.75]}
  - {id: 24, start: [4.5, 2.25], goal: [14.5, 0.75]}
  - {id: 25, start: [0.0, 3.75], goal: [10.0, 5.25]}
  - {id: 26, start: [1.5, 3.75], goal: [11.5, 5.25]}
  - {id: 27, start: [3.0, 3.75], goal: [13.0, 5.25]}
  - {id: 28, start: [4.5, 3.75], goal: [14.5, 5.25]}
  - {id: 29, start: [0.0, 5.25], goal: [10.0, 3.75]}
  - {id: 30, start: [1.5, 5.25], goal: [11.5, 3.75]}
  - {id: 31, start: [3.0, 5.25], goal: [13.0, 3.75]}
  - {id: 32, start: [4.5, 5.25], goal: [14.5, 3.75]}
