# yaml-language-server: $schema=../blocks/schema/diagram.schema.json
name: figure1_subsystems
description: >
  Figure 1 with its structure: trajectory -> adaptive impedance controller -> arm
  (and the wall). The controller is the subsystem file
  components/adaptive_impedance_controller.yaml with the paper's gains; the run
  computes what figure1.yaml computes, bit for bit (the same blocks, the same
  operations in the same order), under scoped names (controller.impedance.xa).
base_step: dt               # s, the base tick: the sample time below
duration: 10.0              # s

parameters:
  dt: 0.001                 # s, controller and filter sample time (ours)
  m1: 1.0                   # kg
  m2: 1.0                   # kg
  x1e: 0.65                 # m, wall position
  ke: 1000.0                # N/m, wall stiffness
  be: 10.0                  # N s/m, wall damping

blocks:
  trajectory:               # xd(t) (ours), with exact derivatives
    type: trajectory
    xd: ["0.5 + 0.15*(1 - cos(pi*t/10))", "0.1*sin(pi*t/5)"]
  controller:               # the paper's controller, its gains the paper's (the file's defaults)
    type: subsystem
    file: components/adaptive_impedance_controller.yaml
    parameters: {dt: dt, M: 1.0, B: 10.0, K: 25.0, Kp: 30.0, Kv: 15.0, Gamma: 0.5, lam: 15.0}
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

connections:
  - trajectory.xd -> controller.xd
  - trajectory.xd_dot -> controller.xd_dot
  - trajectory.xd_ddot -> controller.xd_ddot
  - arm.x -> controller.x
  - arm.x_dot -> controller.x_dot
  - arm.q -> controller.q
  - arm.qd -> controller.qd
  - arm.F -> controller.F
  - controller.Fa -> arm.Fa

record: [trajectory.xd, trajectory.xd_dot, arm.x, arm.x_dot, arm.q, arm.qd, arm.F,
         controller.impedance.xa, controller.impedance.xa_dot, controller.lambda_filter.v,
         controller.Fa, controller.adaptive.theta_hat, controller.xi.y, controller.xi_dot.y]

plots:
  - title: "Figure 3: desired and actual trajectories"
    file: figure3_trajectories
    axes:
      - signals: ["trajectory.xd[0]", "arm.x[0]"]
        labels: ['$x_{1d}$', '$x_1$']
        ylabel: '$x_1$ (m)'
        hlines: [{value: x1e, label: wall}]
        markers: [{signal: "arm.x[0]", reaches: x1e, label: contact}]
      - signals: ["arm.F[0]"]
        labels: ['$F_1$']
        ylabel: 'contact force $F_1$ (N)'
        xlabel: t (s)
  - title: "Figure 4: impedance errors"
    file: figure4_impedance_errors
    signals: ["controller.xi.y[0]", "controller.xi.y[1]"]
    labels: ['$\xi_1$', '$\xi_2$']
    ylabel: 'impedance error $\xi$ (m)'
    xlabel: t (s)
  - title: "Figure 5: estimated parameters"
    file: figure5_estimated_parameters
    signals: ["controller.adaptive.theta_hat[0]", "controller.adaptive.theta_hat[1]"]
    labels: ['$\hat\theta_1$', '$\hat\theta_2$']
    ylabel: 'estimated mass $\hat\theta$ (kg)'
    xlabel: t (s)
    hlines: [{value: m1, label: true m1 = m2}]
