name: pid_sweep
description: >
  (tests/sweep) pid_multirate.yaml with a sweep section:
  A discrete PID controller at 10 ms driving a lightly damped second-order
  plant simulated at 1 ms, with the control effort saturated: a multi-rate
  loop written with tf literals.
base_step: 0.001            # s
duration: 4.0               # s

parameters:
  wn: 6.0                   # rad/s, plant natural frequency
  zeta: 0.2                 # plant damping ratio
  Kp: 3.0
  Ki: 4.0
  Kd: 0.4
  tau_d: 0.02               # s, derivative filter time constant
  u_max: 10.0

blocks:
  reference:
    type: step
    step_time: 0.5
    final: 1.0
  error:
    type: sum
    signs: "+-"
  pid:
    type: lti
    system: {tf: "Kp + Ki/s + Kd*s/(tau_d*s + 1)"}
    dt: 0.01
    method: tustin
  limit:
    type: saturation
    lower: -u_max
    upper: u_max
  plant:
    type: lti
    system: {tf: {num: ["wn**2"], den: [1, "2*zeta*wn", "wn**2"]}}
    dt: 0.001

connections:
  - reference.y -> error.u1
  - plant.y -> error.u2
  - error.y -> pid.u
  - pid.y -> limit.u
  - limit.y -> plant.u

record: [reference.y, plant.y, limit.y]

sweep:
  parameters:
    reference.final: {linspace: [0.5, 2, 4]}
    limit.upper: [2, 10]
  metrics:
    overshoot: max(plant.y) - 1
    final_y: final(plant.y)
    rise: first_time(plant.y >= 0.5)
    effort: rms(limit.y, 0.5, 2)
    area: integral(reference.y - plant.y)
  keep: [plant.y]
  decimate: 10
  chunk: 4
