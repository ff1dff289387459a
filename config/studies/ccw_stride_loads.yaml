# Thesis sec. 5.2 (counter-clockwise curve, R = 1.5 m, one-stride formulation): the load study. (The thesis's
# text calls the torque figure "5.30"; its caption and place make it Figure 5.20.)
name: ccw_stride_loads
description: >-
  Counter-clockwise jogging along a curve of radius 1.5 m, one-stride formulation, at 2 m/s: no load, a 40 lb
  (18.14 kg) and an 80 lb (36.29 kg) backpack (thesis sec. 5.2): hip and knee torques (Figure 5.20),
  vertical, fore-aft and lateral GRF in body weights (Figures 5.21, 5.22, 5.23), joint angles (Figure 5.24);
  the unloaded CCW jog's motion slices are Figure 5.14.
base_task: ../tasks/straight_stride.yaml
overrides: {path: ccw, radius_m: 1.5}
thesis_figures:
  joint_torques: "5.20"
  grf: "5.21, 5.22, 5.23"
  joint_angles: "5.24"
  slices: "5.14 (no load)"
cases:
  - name: ccw_no_load
    label: CCW, no load
  - name: ccw_backpack_40lb
    label: CCW, 40 lb backpack
    overrides: {loads: {backpack_kg: 18.14}}
  - name: ccw_backpack_80lb
    label: CCW, 80 lb backpack
    overrides: {loads: {backpack_kg: 36.29}}
