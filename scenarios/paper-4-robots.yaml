name: paper-4-robots
description: Scenario 1 of the paper; robots 1 and 2 cross.
seed: 1
algorithm: adaptive          # direct | collision-only | fixed-topology | adaptive
leader: 1
time:
  t_max: 30.0                # s, the mission is cut off here
  Ts: 0.5                    # routing update period
  Tc: 0.5                    # planning update period
  Tp: 2.0                    # planning horizon
robot_defaults:
  radius: 0.15
  comm_range: 3.0
  sensor_range: 1.5
  max_speed: 1.0
  max_accel: 1.0
robots:
  - {id: 1, start: [0.0, 0.0], goal: [8.0, 2.0]}
  - {id: 2, start: [0.0, 2.0], goal: [8.0, 0.0]}
  - {id: 3, start: [0.0, 4.8], goal: [8.0, 4.7]}
  - {id: 4, start: [0.0, -2.9], goal: [8.0, -2.8]}
radio:
  delay: {model: constant, value: 0.002}   # or {model: uniform, low:, high:}
  loss: 0.0                                # per-receiver drop probability
planner:
  profile: safe              # or paper: Algorithms 3-4 as written (knots 4, SLSQP)
  compute_time: 0.0
goal_tolerance: 0.05
