name: figure1_fit
description: >
  Which wall explains a measured contact force? Figure 1 (figure1.yaml) against a
  wall of ke = 3000 N/m and be = 25 N s/m, its contact force measured by a sensor
  with white noise of 0.1 N standard deviation (seeded). `blocks run
  diagrams/figure1_fit.yaml --out measured` makes the "measured" record
  (measured/results.csv, column sensor.y[0]); `blocks fit diagrams/figure1_fit.yaml
  --data measured/results.csv` then estimates ke and be from it, starting from
  1000 and 10, with confidence intervals (docs/theory.md, "Fitting the wall").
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
  ke: 3000.0                # N/m, wall stiffness (the truth the fit recovers)
  be: 25.0                  # N s/m, wall damping (likewise)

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
  sensor_noise:             # the force sensor's noise: 0.1 N standard deviation, 1 kHz
    type: noise
    variance: [0.01, 0.01]
    dt: dt
    seed: 1
    width: 2
  sensor:                   # the measured force, F + noise
    type: sum
    signs: "++"
    width: 2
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
  - arm.F -> sensor.u1
  - sensor_noise.y -> sensor.u2
  - controller.Fa -> arm.Fa

record: [sensor.y, trajectory.xd, trajectory.xd_dot, arm.x, arm.x_dot, arm.q, arm.qd, arm.F,
         impedance.xa, impedance.xa_dot, lambda_filter.v, controller.Fa,
         controller.theta_hat, xi.y, xi_dot.y]

plots:
  - title: "Figure 3: desired and actual trajectories"
    file: figure3_trajectories
    axes:
      - signals: ["trajectory.xd[0]", "arm.x[0]"]
        labels: ['$x_{1d}$', '$x_1$']
        ylabel: '$x_1$ (m)'
        hlines: [{value: x1e, label: wall}]
        markers: [{signal: "arm.x[0]", reaches: x1e, label: contact}]
      - signals: ["trajectory.xd[1]", "arm.x[1]"]
        labels: ['$x_{2d}$', '$x_2$']
        ylabel: '$x_2$ (m)'
      - signals: ["arm.F[0]"]
        labels: ['$F_1$']
        ylabel: 'contact force $F_1$ (N)'
        xlabel: t (s)
        markers: [{signal: "arm.x[0]", reaches: x1e, label: contact}]
  - title: "Figure 4: impedance errors"
    file: figure4_impedance_errors
    axes:
      - signals: ["xi.y[0]", "xi.y[1]"]
        labels: ['$\xi_1$', '$\xi_2$']
        ylabel: 'impedance error $\xi$ (m)'
      - signals: ["xi_dot.y[0]", "xi_dot.y[1]"]
        labels: ['$\dot\xi_1$', '$\dot\xi_2$']
        ylabel: '$\dot\xi$ (m/s)'
        xlabel: t (s)
  - title: "Figure 5: estimated parameters"
    file: figure5_estimated_parameters
    axes:
      - signals: ["controller.theta_hat[0]", "controller.theta_hat[1]"]
        labels: ['$\hat\theta_1$ (estimate of $m_1$)', '$\hat\theta_2$ (estimate of $m_2$)']
        ylabel: 'estimated mass $\hat\theta$ (kg)'
        xlabel: t (s)
        hlines: [{value: m1, label: true m1 = m2}]

fit:
  parameters:               # the estimated parameters: where the fit starts, and bounds
    ke: {start: 1000, bounds: [100, 100000]}    # N/m
    be: {start: 10, bounds: [0.1, 1000]}        # N s/m
  signals:                  # the model's signal -> the measured data's column
    arm.F[0]: sensor.y[0]
