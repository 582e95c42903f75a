name: pid_lookup
description: >
  A tank's level held by a discrete PID through a nonlinear valve: the PID's
  command (an opening from 0 to 1, with clamping anti-windup) goes through the
  valve's characteristic (a lookup table), times a supply pressure that
  varies (a product), into the tank (an integrator limited to its height)
  that a constant demand drains.
base_step: 0.01             # s
duration: 20.0              # s

parameters:
  area: 2.0                 # m², tank cross-section
  q_max: 0.5                # m³/s, flow through the open valve at nominal pressure
  demand: 0.15              # m³/s, outflow
  Kp: 3.0                   # 1/m
  Ki: 0.6                   # 1/(m·s)
  Kd: 0.5                   # s/m
  Tf: 0.2                   # s, derivative filter time constant

blocks:
  reference:
    type: step
    step_time: 1.0
    initial: 0.5
    final: 1.5              # m
  error:
    type: sum
    signs: "+-"
  pid:
    type: pid
    Kp: Kp
    Ki: Ki
    Kd: Kd
    Tf: Tf
    dt: 0.05
    lower: 0.0
    upper: 1.0
    method: backward_euler
  valve:                    # opening -> share of the full flow (an equal-percentage-like curve)
    type: lookup_table
    breakpoints: [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    values: [0.0, 0.04, 0.12, 0.3, 0.62, 1.0]
  supply:                   # relative supply pressure, with a slow ripple
    type: sine
    amplitude: 0.15
    frequency: 0.1          # Hz
    bias: 1.0
  flow:
    type: product
    ops: "**"
  full_flow:
    type: gain
    K: q_max
  drain:
    type: constant
    value: demand
  net:
    type: sum
    signs: "+-"
  tank:                     # level = ∫ (inflow - outflow) / area, between empty and full
    type: integrator
    K: 1 / area
    dt: 0.01
    initial: 0.5
    lower: 0.0
    upper: 2.0              # m

connections:
  - reference.y -> error.u1
  - tank.y -> error.u2
  - error.y -> pid.e
  - pid.u -> valve.u
  - valve.y -> flow.u1
  - supply.y -> flow.u2
  - flow.y -> full_flow.u
  - full_flow.y -> net.u1
  - drain.y -> net.u2
  - net.y -> tank.u

record: [reference.y, tank.y, pid.u, full_flow.y]

plots:
  - title: Tank level under PID control through a nonlinear valve
    axes:
      - signals: [reference.y, tank.y]
        labels: [reference, level]
        ylabel: level (m)
      - signals: [pid.u]
        labels: [valve opening]
        ylabel: opening
        hlines: [0.0, 1.0]
      - signals: [full_flow.y]
        labels: [inflow]
        ylabel: flow (m³/s)
        hlines: [{value: demand, label: demand}]
