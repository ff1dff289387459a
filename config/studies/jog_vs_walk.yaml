# Thesis sec. 4.2: the one-stride jog against the one-stride walk, and the walk driven at jogging speed.
name: jog_vs_walk
description: >-
  Jogging against walking, one-stride formulation, straight path, no load (thesis sec. 4.2): the jog at
  2 m/s (motion slices Figure 4.1) and the walk at 0.8 m/s with a 0.5 m step, the baseline of the thesis's
  hip and knee torques (Figure 4.2), vertical, fore-aft and lateral GRF in body weights (Figures 4.3, 4.4,
  4.5) and hip and knee angles (Figure 4.6); and the walk at 2 m/s with a 0.5 m step (Figure 4.12), which
  within the model's strength has no solution, and which a subject twice as strong can do.
base_task: ../tasks/straight_stride.yaml
thesis_figures:
  joint_torques: "4.2"
  grf: "4.3, 4.4, 4.5"
  joint_angles: "4.6"
  slices: "4.1 (jog), 4.12 (walk at 2 m/s: the strength x 2 case)"
cases:
  - name: jog
    label: jog, 2 m/s
  - name: walk
    label: walk, 0.8 m/s
    overrides: {gait: walk, speed_mps: 0.8, step_length_m: 0.5}   # thesis sec. 4.2: "0.8 m/s ... step length of 0.5"
  - name: walk_2mps
    label: walk, 2 m/s
    overrides: {gait: walk, speed_mps: 2.0, step_length_m: 0.5}   # thesis sec. 4.2, Figure 4.12
    # The thesis drew its walk at 2 m/s and found it "does not look natural". Within the strength under which
    # the jog solves at the same speed, the walking formulation has no solution at all (docs/formulation.md,
    # "The walking baseline"): IPOPT ends Infeasible_Problem_Detected. That is this case's result.
    expected_failure: the walk at 2 m/s with a 0.5 m step needs more strength than the model has
  - name: walk_2mps_strength_x2
    label: walk, 2 m/s, strength x 2
    # The same walk by a subject twice as strong (every torque limit x 2, and so the effort's |tau|max of
    # eq. 2.4): the motion of Figure 4.12, and how much strength it takes (the metrics' peak torques against
    # config/torque_limits.yaml's: e.g. hip rotation 126 N*m against 70 in session 13's run).
    overrides: {gait: walk, speed_mps: 2.0, step_length_m: 0.5, subject: {strength_scale: 2.0}}
