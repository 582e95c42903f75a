name: figure1_continuous
description: >
  The paper's Figure 1 as written: the same loop as figure1.yaml, every block
  continuous (dt 0, Simulink's sample time of a continuous block). The impedance
  filter, the lambda filter and the update law of the adaptive controller are
  differential equations, integrated with the arm by the run's solver; the wall's
  contact is an event that the solver locates in time (to 1e-12 s), not a tick.
  Default scenario of model.md; docs/theory.md says which values are the paper's
  and which ours.
base_step: 0.001            # s, the grid the results are recorded on (no block is sampled)
duration: 10.0              # s
solver:                     # the continuous states, integrated together between ticks
  method: dopri5            # no tick ends a step (nothing is sampled): the 1 ms rows are
  rtol: 1.0e-8              #   dense output, within 1e-9 m of a tight solve (780 steps;
  atol: 1.0e-10             #   tests/figure1/test_continuous_loop.py)

parameters:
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
    dt: 0                   # continuous: q, qdot integrated, the wall's contact an event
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
    dt: 0                   # continuous: the filter's ODE, nothing sampled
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
    dt: 0                   # continuous
  controller:               # Fa = Phi theta_hat - F, theta_hat' = -Gamma Phi^T v   (eqs. 8, 12, 13)
    type: adaptive_impedance_controller
    Kp: Kp
    Kv: Kv
    Gamma: Gamma
    l1: 1.0
    l2: 1.0
    g: 9.81
    theta0: [0.0, 0.0]      # kg, the paper's initial guess
    dt: 0                   # continuous: theta_hat integrated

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

plots:
  - title: "Figure 3: desired and actual trajectories"
    file: figure3_trajectories
    axes:
      - signals: ["trajectory.xd[0]", "arm.x[0]"]
        labels: [x1d, x1]
        ylabel: x1 (m)
        hlines: [{value: x1e, label: wall}]
      - signals: ["trajectory.xd[1]", "arm.x[1]"]
        labels: [x2d, x2]
        ylabel: x2 (m)
      - signals: ["arm.F[0]"]
        labels: [F1]
        ylabel: contact force (N)
        xlabel: t (s)
  - title: "Figure 4: impedance errors"
    file: figure4_impedance_errors
    axes:
      - signals: ["xi.y[0]", "xi.y[1]"]
        labels: [xi1, xi2]
        ylabel: xi (m)
      - signals: ["xi_dot.y[0]", "xi_dot.y[1]"]
        labels: [xi1 rate, xi2 rate]
        ylabel: xi rate (m/s)
        xlabel: t (s)
  - title: "Figure 5: estimated parameters"
    file: figure5_estimated_parameters
    axes:
      - signals: ["controller.theta_hat[0]", "controller.theta_hat[1]"]
        labels: [theta1 = m1 estimate, theta2 = m2 estimate]
        ylabel: kg
        xlabel: t (s)
        hlines: [{value: m1, label: true m1 = m2}]
