# Thesis sec. 3.2 (one-step formulation, straight path): the load study.
name: straight_step_loads
description: >-
  Straight jogging, one-step formulation (the left step, T = L / v), at 2 m/s: no load, a 40 lb (18.14 kg)
  and an 80 lb (36.29 kg) backpack (thesis sec. 3.2): hip and knee torques (Figure 3.8), vertical, fore-aft
  and lateral GRF in body weights (Figures 3.9, 3.10, 3.11), joint angles (Figure 3.12); the unloaded step's
  motion slices are Figure 3.2.
base_task: ../tasks/straight_stride.yaml
overrides: {formulation: step}
thesis_figures:
  joint_torques: "3.8"
  grf: "3.9, 3.10, 3.11"
  joint_angles: "3.12"
  slices: "3.2 (no load)"
cases:
  - name: step_no_load
    label: no load
  - name: step_backpack_40lb
    label: 40 lb backpack
    overrides: {loads: {backpack_kg: 18.14}}
  - name: step_backpack_80lb
    label: 80 lb backpack
    overrides: {loads: {backpack_kg: 36.29}}
