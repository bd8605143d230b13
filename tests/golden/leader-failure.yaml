# The leader fails and recovers; the next robot in the team's order leads
# meanwhile.
name: leader-failure
leader: a
algorithm: direct
seed: 5
time: {t_max: 7.0}
radio:
  jitter: {model: uniform, max: 0.004}
events:
  - {t: 1.2, fail: a}
  - {t: 4.2, recover: a}
robots:
  - {id: a, start: [0, 0], goal: [2, 0]}
  - {id: b, start: [0, 2], goal: [2, 2]}
  - {id: c, start: [0, 4], goal: [2, 4]}
