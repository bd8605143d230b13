# Scenario 2 of the paper (Fig. 12), designed in its spirit; the paper only
# draws it. 16 robots start in a column at x = 0 and end in a column at
# x = 10, the paper's extent. With Rbar = 3 m a column of 16 robots linked
# only to its nearest neighbours needs a spacing above 1.5 m, so the robots
# are 1.7 m apart and y spans -12.75..12.75 m, somewhat more than the
# figure's -10..10 m. In every block of four, from the bottom, robots a, b,
# c, d go to the places of c, d, a, b: each pair crosses the other, which
# breaks the chain under collision-only planning (robots on their way
# between blocks lose their only links), while the goal column is as
# connected as the start. The leader, robot 1, sits at the bottom end of
# the column, the gateway at the edge of the team as in scenario 1.
# docs/results.md has the measured numbers, and how they move with the
# spacing and with the leader mid-column (robot 8).
name: paper-16-robots
description: Scenario 2 of the paper after Fig. 12; 16 robots, crossing in blocks of four.
seed: 1
algorithm: adaptive
leader: 1
time:
  t_max: 40.0
  Ts: 0.5
  Tc: 0.5
  Tp: 2.0
robot_defaults:
  radius: 0.15
  comm_range: 3.0
  sensor_range: 1.5
  max_speed: 1.0
  max_accel: 1.0
robots:
  - {id: 1, start: [0.0, -12.75], goal: [10.0, -9.35]}
  - {id: 2, start: [0.0, -11.05], goal: [10.0, -7.65]}
  - {id: 3, start: [0.0, -9.35], goal: [10.0, -12.75]}
  - {id: 4, start: [0.0, -7.65], goal: [10.0, -11.05]}
  - {id: 5, start: [0.0, -5.95], goal: [10.0, -2.55]}
  - {id: 6, start: [0.0, -4.25], goal: [10.0, -0.85]}
  - {id: 7, start: [0.0, -2.55], goal: [10.0, -5.95]}
  - {id: 8, start: [0.0, -0.85], goal: [10.0, -4.25]}
  - {id: 9, start: [0.0, 0.85], goal: [10.0, 4.25]}
  - {id: 10, start: [0.0, 2.55], goal: [10.0, 5.95]}
  - {id: 11, start: [0.0, 4.25], goal: [10.0, 0.85]}
  - {id: 12, start: [0.0, 5.95], goal: [10.0, 2.55]}
  - {id: 13, start: [0.0, 7.65], goal: [10.0, 11.05]}
  - {id: 14, start: [0.0, 9.35], goal: [10.0, 12.75]}
  - {id: 15, start: [0.0, 11.05], goal: [10.0, 7.65]}
  - {id: 16, start: [0.0, 12.75], goal: [10.0, 9.35]}
radio:
  delay: {model: constant, value: 0.002}
  loss: 0.0
planner:
  profile: safe              # or paper: Algorithms 3-4 as written (knots 4, SLSQP)
  compute_time: 0.0
goal_tolerance: 0.05
