# The base of scenarios/sweeps/team-size.yaml: a generated team in the
# pattern of paper-16-robots (a column crossing in blocks of four), robot 1
# at the bottom leading. The sweep overrides robots.count.
name: team-size
description: A crossing column of generated robots; the sweep varies its size.
seed: 1
algorithm: adaptive
leader: 1
time:
  t_max: 40.0
robots: {generate: crossing-columns, count: 16, spacing: 1.7, length: 10.0}
