# yaml-language-server: $schema=../blocks/schema/diagram.schema.json
name: figure1_two_arms
description: >
  The adaptive impedance controller of components/ used twice: two arms follow the
  same trajectory, each against its own wall, each under its own controller. The
  soft one has the paper's gains (arm and wall as in figure1.yaml: it computes what
  figure1.yaml computes); the stiff one wants a stiffer, better damped impedance
  (K = 100 I N/m, B = 20 I N s/m) and adapts faster, against a nearer and harder wall.
base_step: dt
duration: 10.0

parameters:
  dt: 0.001                 # s
  m1: 1.0                   # kg, both arms' masses
  m2: 1.0

blocks:
  trajectory:
    type: trajectory
    xd: ["0.5 + 0.15*(1 - cos(pi*t/10))", "0.1*sin(pi*t/5)"]
  soft:                     # the paper's controller (the component's defaults)
    type: subsystem
    file: components/adaptive_impedance_controller.yaml
    parameters: {dt: dt}
  stiff:                    # another impedance and a faster adaptation
    type: subsystem
    file: components/adaptive_impedance_controller.yaml
    parameters: {dt: dt, K: 100.0, B: 20.0, Gamma: 2.0}
  soft_arm:                 # against the wall of figure1.yaml
    type: two_link_arm
    m1: m1
    m2: m2
    x1e: 0.65
    ke: 1000.0
    be: 10.0
    X0: [0.5, 0.0]
    dt: dt
  stiff_arm:                # against a nearer, harder wall
    type: two_link_arm
    m1: m1
    m2: m2
    x1e: 0.62
    ke: 5000.0
    be: 20.0
    X0: [0.5, 0.0]
    dt: dt

connections:
  - trajectory.xd -> soft.xd, stiff.xd
  - trajectory.xd_dot -> soft.xd_dot, stiff.xd_dot
  - trajectory.xd_ddot -> soft.xd_ddot, stiff.xd_ddot
  - soft_arm.x -> soft.x
  - soft_arm.x_dot -> soft.x_dot
  - soft_arm.q -> soft.q
  - soft_arm.qd -> soft.qd
  - soft_arm.F -> soft.F
  - soft.Fa -> soft_arm.Fa
  - stiff_arm.x -> stiff.x
  - stiff_arm.x_dot -> stiff.x_dot
  - stiff_arm.q -> stiff.q
  - stiff_arm.qd -> stiff.qd
  - stiff_arm.F -> stiff.F
  - stiff.Fa -> stiff_arm.Fa

record: [trajectory.xd, soft_arm.x, soft_arm.F, stiff_arm.x, stiff_arm.F,
         soft.adaptive.theta_hat, stiff.adaptive.theta_hat]

plots:
  - title: Two arms, two walls
    file: two_arms
    axes:
      - signals: ["trajectory.xd[0]", "soft_arm.x[0]", "stiff_arm.x[0]"]
        labels: ['$x_{1d}$', '$x_1$ soft', '$x_1$ stiff']
        ylabel: '$x_1$ (m)'
        hlines: [{value: 0.65, label: soft wall}, {value: 0.62, label: stiff wall}]
      - signals: ["soft_arm.F[0]", "stiff_arm.F[0]"]
        labels: ['$F_1$ soft', '$F_1$ stiff']
        ylabel: 'contact force $F_1$ (N)'
      - signals: ["soft.adaptive.theta_hat[0]", "stiff.adaptive.theta_hat[0]"]
        labels: ['$\hat\theta_1$ soft', '$\hat\theta_1$ stiff']
        ylabel: '$\hat\theta_1$ (kg)'
        xlabel: t (s)
