# Thesis sec. 4.2 (one-stride formulation, straight path): the load study. Run it with
# `jog-study run straight_stride_loads --out studies/` (docs/studies.md).
name: straight_stride_loads
description: >-
  Straight jogging, one-stride formulation, at 2 m/s: no load, a 40 lb (18.14 kg) and an 80 lb (36.29 kg)
  backpack (thesis sec. 4.2): hip and knee torques (Figure 4.7), vertical, fore-aft and lateral GRF in body
  weights (Figures 4.8, 4.9, 4.10), hip and knee angles (Figure 4.11); the unloaded jog's motion slices are
  Figure 4.1.
base_task: ../tasks/straight_stride.yaml
thesis_figures:
  joint_torques: "4.7"
  grf: "4.8, 4.9, 4.10"
  joint_angles: "4.11"
  slices: "4.1 (no load)"
cases:
  - name: no_load
    label: no load
  - name: backpack_40lb
    label: 40 lb backpack
    overrides: {loads: {backpack_kg: 18.14}}   # 40 lb x 0.45359237 kg/lb
  - name: backpack_80lb
    label: 80 lb backpack
    overrides: {loads: {backpack_kg: 36.29}}   # 80 lb x 0.45359237 kg/lb
