# Thesis sec. 5.2.2: the counter-clockwise jog compared with the straight one (both one stride, no load).
name: straight_vs_ccw
description: >-
  Straight against counter-clockwise jogging (curve radius 1.5 m), one-stride formulation, 2 m/s, no load
  (thesis sec. 5.2.2): CCW motion slices (Figure 5.14), hip and knee torques (Figure 5.15), vertical,
  fore-aft and lateral GRF in body weights (Figures 5.16, 5.17, 5.18), hip and knee angles (Figure 5.19).
base_task: ../tasks/straight_stride.yaml
thesis_figures:
  joint_torques: "5.15"
  grf: "5.16, 5.17, 5.18"
  joint_angles: "5.19"
  slices: "5.14 (CCW)"
cases:
  - name: straight
    label: straight
  - name: ccw
    label: CCW, R = 1.5 m
    overrides: {path: ccw, radius_m: 1.5}
