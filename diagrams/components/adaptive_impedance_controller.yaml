# yaml-language-server: $schema=../../blocks/schema/diagram.schema.json
name: adaptive_impedance_controller
description: >
  The paper's adaptive impedance controller as one subsystem (Figure 1 without the
  trajectory and the arm): the impedance filter of the force error (external loop,
  eq. 5), the modified references x0 = xd + xa (eq. 6), the impedance errors, the
  lambda filter (eq. 10) and the adaptive inverse-dynamics law (eqs. 7, 8, 12, 13).
  Its defaults are the paper's values (docs/theory.md, "The scenario").

parameters:
  dt: 0.001                 # s, sample time of the filters and the controller (ours)
  M: 1.0                    # kg, desired inertia M = M I
  B: 10.0                   # N s/m, desired damping B = B I
  K: 25.0                   # N/m, desired stiffness K = K I
  Kp: 30.0                  # 1/s^2
  Kv: 15.0                  # 1/s
  Gamma: 0.5                # adaptation gain
  lam: 15.0                 # 1/s, pole of the lambda filter
  l1: 1.0                   # m, link lengths the controller assumes
  l2: 1.0
  g: 9.81                   # m/s^2, gravity the controller assumes
  theta0: [0.0, 0.0]        # kg, initial estimate of (m1, m2)
  Fd: [0.0, 0.0]            # N, desired contact force (ours: none)

inputs:
  xd: {to: x0.u1, width: 2, unit: m}                 # desired trajectory
  xd_dot: {to: x0_dot.u1, width: 2, unit: m/s}
  xd_ddot: {to: x0_ddot.u1, width: 2, unit: m/s^2}
  x: {to: xi.u1, width: 2, unit: m}                   # the arm's end point
  x_dot: {to: [xi_dot.u1, adaptive.x_dot], width: 2, unit: m/s}
  q: {to: adaptive.q, width: 2, unit: rad}             # joint angles
  qd: {to: adaptive.qd, width: 2, unit: rad/s}
  F: {to: [force_error.u1, adaptive.F], width: 2, unit: N}  # contact force on the arm

outputs:
  Fa: {from: adaptive.Fa, width: 2, unit: N}          # the actuator force

blocks:
  desired_force:
    type: constant
    value: Fd
  force_error:              # F~ = F - Fd
    type: sum
    signs: "+-"
    width: 2
  impedance:                # xa = (M s^2 + B s + K)^-1 F~   (eq. 5)
    type: impedance_filter
    M: M
    B: B
    K: K
    dt: dt
  x0:                       # x0 = xd + xa   (eq. 6)
    type: sum
    signs: "++"
    width: 2
  x0_dot:
    type: sum
    signs: "++"
    width: 2
  x0_ddot:
    type: sum
    signs: "++"
    width: 2
  xi:                       # e0 = x - x0, the impedance error xi
    type: sum
    signs: "+-"
    width: 2
  xi_dot:                   # de0/dt = xdot - x0dot
    type: sum
    signs: "+-"
    width: 2
  lambda_filter:            # v = ((s+Kv)/(s+lam)) de0 + (Kp/(s+lam)) e0   (eq. 10)
    type: lambda_filter
    Kp: Kp
    Kv: Kv
    lam: lam
    dt: dt
  adaptive:                 # Fa = Phi theta_hat - F, theta_hat' = -Gamma Phi^T v   (eqs. 8, 12, 13)
    type: adaptive_impedance_controller
    Kp: Kp
    Kv: Kv
    Gamma: Gamma
    l1: l1
    l2: l2
    g: g
    theta0: theta0
    dt: dt

connections:
  - desired_force.y -> force_error.u2
  - force_error.y -> impedance.F_error
  - impedance.xa -> x0.u2
  - impedance.xa_dot -> x0_dot.u2
  - impedance.xa_ddot -> x0_ddot.u2
  - x0.y -> xi.u2
  - x0_dot.y -> xi_dot.u2
  - xi.y -> lambda_filter.e0
  - xi_dot.y -> lambda_filter.e0_dot
  - x0_ddot.y -> adaptive.x0_ddot
  - xi.y -> adaptive.e0
  - xi_dot.y -> adaptive.e0_dot
  - lambda_filter.v -> adaptive.v
