# Two robots crossing under adaptive planning: the optimiser's plans go into
# the fingerprint through the PLAN messages.
name: planner-pair
leader: 1
algorithm: adaptive
seed: 3
time: {t_max: 10.0}
robots:
  - {id: 1, start: [0, 0], goal: [4, 1]}
  - {id: 2, start: [0, 1], goal: [4, 0]}
