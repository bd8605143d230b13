name: small
seed: 3
algorithm: direct
leader: a
time:
  t_max: 12.0
  Ts: 0.5
  Tc: 0.5
  Tp: 2.0
robot_defaults:
  radius: 0.15
  comm_range: 3.0
robots:
  - {id: a, start: [0.0, 0.0], goal: [4.0, 0.0]}
  - {id: b, start: [0.0, 1.0], goal: [4.0, 1.0]}
  - {id: c, start: [0.0, 2.0], goal: [3.0, 4.0]}
radio:
  delay: {model: uniform, low: 0.001, high: 0.01}
  loss: 0.1
