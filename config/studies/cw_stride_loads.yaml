# Thesis sec. 5.1 (clockwise curve, R = 1.5 m, one-stride formulation): the load study.
name: cw_stride_loads
description: >-
  Clockwise jogging along a curve of radius 1.5 m, one-stride formulation, at 2 m/s: no load, a 40 lb
  (18.14 kg) and an 80 lb (36.29 kg) backpack (thesis sec. 5.1): hip and knee torques (Figure 5.9), vertical,
  fore-aft and lateral GRF in body weights (Figures 5.10, 5.11, 5.12), joint angles (Figure 5.13); the
  unloaded CW jog's motion slices are Figure 5.3.
base_task: ../tasks/straight_stride.yaml
overrides: {path: cw, radius_m: 1.5}
thesis_figures:
  joint_torques: "5.9"
  grf: "5.10, 5.11, 5.12"
  joint_angles: "5.13"
  slices: "5.3 (no load)"
cases:
  - name: cw_no_load
    label: CW, no load
  - name: cw_backpack_40lb
    label: CW, 40 lb backpack
    overrides: {loads: {backpack_kg: 18.14}}
  - name: cw_backpack_80lb
    label: CW, 80 lb backpack
    overrides: {loads: {backpack_kg: 36.29}}
