# Three robots moving straight (direct) over a faulty radio: uniform delays,
# exponential jitter, Bernoulli and Gilbert–Elliott loss.
name: radio-faults
leader: 1
algorithm: direct
seed: 11
time: {t_max: 6.0}
radio:
  delay: {model: uniform, low: 0.001, high: 0.01}
  jitter: {model: exponential, mean: 0.003}
  loss: 0.1
  burst: {p_bad: 0.1, p_good: 0.3}
robots:
  - {id: 1, start: [0, 0], goal: [3, 0]}
  - {id: 2, start: [0, 2], goal: [3, 2]}
  - {id: 3, start: [0, 4], goal: [3, 4]}
