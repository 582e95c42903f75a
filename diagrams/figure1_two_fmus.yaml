name: figure1_two_fmus
description: >
  Figure 1 as two FMUs exported from figure1.yaml, co-simulated by blocks: the
  controller side (trajectory, impedance and lambda filters, sums, adaptive
  controller) in one, the arm and its wall in the other. blocks runs the
  controller side's direct feedthrough (q to Fa) within each tick, so this
  equals figure1.yaml. Build the FMUs first, from the repository root:
    blocks fmu export diagrams/figure1.yaml --without arm --name controller_side -o build/controller_side.fmu
    blocks fmu export diagrams/figure1.yaml arm -o build/arm.fmu
  (the paths below are relative to this file's folder).
base_step: 0.001            # s, the communication step of both FMUs
duration: 10.0              # s

blocks:
  controller_side:          # its ports are named after the variables, controller.q -> controller_q
    type: fmu
    path: ../build/controller_side.fmu
    dt: 0.001
  arm:
    type: fmu
    path: ../build/arm.fmu
    dt: 0.001
    outputs: [q, qd, x, x_dot, F]

connections:
  - arm.q -> controller_side.controller_q
  - arm.qd -> controller_side.controller_qd
  - arm.x -> controller_side.xi_u1
  - arm.x_dot -> controller_side.xi_dot_u1
  - arm.x_dot -> controller_side.controller_x_dot
  - arm.F -> controller_side.force_error_u1
  - arm.F -> controller_side.controller_F
  - controller_side.controller_Fa -> arm.Fa

record: [arm.x, arm.x_dot, arm.F, controller_side.trajectory_xd, controller_side.controller_Fa,
         controller_side.controller_theta_hat, controller_side.xi_y]

plots:
  - title: "Figure 3 from two FMUs: desired and actual trajectories"
    file: figure3_two_fmus
    axes:
      - signals: ["controller_side.trajectory_xd[0]", "arm.x[0]"]
        labels: [x1d, x1]
        ylabel: x1 (m)
      - signals: ["arm.F[0]"]
        labels: [F1]
        ylabel: contact force (N)
        xlabel: t (s)
