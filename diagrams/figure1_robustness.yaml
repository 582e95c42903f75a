name: figure1_robustness
description: >
  How robust is the paper's controller? Figure 1 (figure1.yaml) swept over
  the wall stiffness ke (100 to 100,000 N/m, log) and the payload m2 (0.5 to
  3 kg) that the adaptive controller must learn: per member the largest
  contact force, the impedance error xi at 10 s, and how far the estimate
  theta_hat(10) is from the true masses. `blocks sweep` runs it (docs/sweeps.md);
  `--set dt='{values: [...]}' --set m2=1` sweeps the sample time instead.
base_step: dt               # s, the base tick: the sample time below
duration: 10.0              # s

parameters:
  dt: 0.001                 # s, controller and filter sample time (ours)
  # the paper's values
  M_imp: 1.0                # kg, desired inertia M = 1 I
  B_imp: 10.0               # N s/m, desired damping B = 10 I
  K_imp: 25.0               # N/m, desired stiffness K = 25 I
  Kp: 30.0                  # 1/s^2
  Kv: 15.0                  # 1/s
  Gamma: 0.5                # adaptation gain
  lam: 15.0                 # 1/s
  # ours
  m1: 1.0                   # kg
  m2: 1.0                   # kg
  x1e: 0.65                 # m, wall position
  ke: 1000.0                # N/m, wall stiffness
  be: 10.0                  # N s/m, wall damping

blocks:
  trajectory:               # xd(t) (ours), with exact derivatives
    type: trajectory
    xd: ["0.5 + 0.15*(1 - cos(pi*t/10))", "0.1*sin(pi*t/5)"]
  arm:                      # the plant and the wall (the paper's model)
    type: two_link_arm
    l1: 1.0
    l2: 1.0
    m1: m1
    m2: m2
    g: 9.81
    x1e: x1e
    ke: ke
    be: be
    X0: [0.5, 0.0]          # m, the paper's X(0); q(0) by inverse kinematics
    dt: dt
  Fd:                       # desired contact force (ours: none)
    type: constant
    value: [0.0, 0.0]
  force_error:              # F~ = F - Fd
    type: sum
    signs: "+-"
    width: 2
  impedance:                # xa = (M s^2 + B s + K)^-1 F~   (eq. 5)
    type: impedance_filter
    M: M_imp
    B: B_imp
    K: K_imp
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
  controller:               # Fa = Phi theta_hat - F, theta_hat' = -Gamma Phi^T v   (eqs. 8, 12, 13)
    type: adaptive_impedance_controller
    Kp: Kp
    Kv: Kv
    Gamma: Gamma
    l1: 1.0
    l2: 1.0
    g: 9.81
    theta0: [0.0, 0.0]      # kg, the paper's initial guess
    dt: dt

connections:
  - arm.F -> force_error.u1
  - Fd.y -> force_error.u2
  - force_error.y -> impedance.F_error
  - trajectory.xd -> x0.u1
  - impedance.xa -> x0.u2
  - trajectory.xd_dot -> x0_dot.u1
  - impedance.xa_dot -> x0_dot.u2
  - trajectory.xd_ddot -> x0_ddot.u1
  - impedance.xa_ddot -> x0_ddot.u2
  - arm.x -> xi.u1
  - x0.y -> xi.u2
  - arm.x_dot -> xi_dot.u1
  - x0_dot.y -> xi_dot.u2
  - xi.y -> lambda_filter.e0
  - xi_dot.y -> lambda_filter.e0_dot
  - x0_ddot.y -> controller.x0_ddot
  - xi.y -> controller.e0
  - xi_dot.y -> controller.e0_dot
  - lambda_filter.v -> controller.v
  - arm.q -> controller.q
  - arm.qd -> controller.qd
  - arm.x_dot -> controller.x_dot
  - arm.F -> controller.F
  - controller.Fa -> arm.Fa

record: [trajectory.xd, trajectory.xd_dot, arm.x, arm.x_dot, arm.q, arm.qd, arm.F,
         impedance.xa, impedance.xa_dot, lambda_filter.v, controller.Fa,
         controller.theta_hat, xi.y, xi_dot.y]

sweep:
  parameters:
    ke: {logspace: [2, 5, 13]}      # N/m: 100 to 100,000, 4 per decade
    m2: {linspace: [0.5, 3.0, 11]}  # kg, the payload the controller learns
  metrics:
    F_max: "max(abs(arm.F[0]))"                       # N, largest contact force
    xi_final: "final(xi.y[0])"                        # m, impedance error at 10 s
    theta_error: "sqrt((final(controller.theta_hat[0]) - m1)**2 + (final(controller.theta_hat[1]) - m2)**2)"  # kg
    contact: "first_time(arm.x[0] >= x1e)"            # s, when the wall is reached
  chunk: 72
