# Thesis sec. 3.2: the one-step jog (left step) against the one-step walk.
name: step_jog_vs_walk
description: >-
  Jogging against walking, one-step formulation (the left step), straight path, no load (thesis sec. 3.2):
  the jog at 2 m/s (motion slices Figure 3.2) and the walk at 0.8 m/s with a 0.5 m step: hip and knee
  torques (Figure 3.3), vertical, fore-aft and lateral GRF in body weights (Figures 3.4, 3.5, 3.6), hip and
  knee angles (Figure 3.7).
base_task: ../tasks/straight_stride.yaml
overrides: {formulation: step}
thesis_figures:
  joint_torques: "3.3"
  grf: "3.4, 3.5, 3.6"
  joint_angles: "3.7"
  slices: "3.2 (jog)"
cases:
  - name: jog_step
    label: jog, 2 m/s
  - name: walk_step
    label: walk, 0.8 m/s
    overrides: {gait: walk, speed_mps: 0.8, step_length_m: 0.5}   # thesis sec. 3.2: "0.8 m/s ... step length of 0.5"
