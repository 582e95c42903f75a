name: blowup
description: >
  (tests/sweep) y[k+1] = 1 + a y[k], y[0] = 0: y[k] = (1 - a^k) / (1 - a) for |a| < 1;
  a huge gain overflows to inf within three ticks.
base_step: 0.01             # s
duration: 0.5               # s

parameters:
  a: 0.5                    # the loop's gain per tick

blocks:
  one: {type: constant, value: 1.0}
  add: {type: sum, signs: "++"}
  gain: {type: gain, K: a}
  delay: {type: unit_delay}

connections:
  - one.y -> add.u1
  - gain.y -> add.u2
  - add.y -> delay.u
  - delay.y -> gain.u

record: [delay.y]

sweep:
  parameters:
    a: [0.5, 1e200, 0.9, -0.5, 1e250, 0.25]
  metrics:
    last: final(delay.y)
    peak: max(abs(delay.y))
    area: integral(delay.y)
    half: first_time(delay.y >= 1)
  keep: [delay.y]
  chunk: 6
