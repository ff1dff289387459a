# Thesis sec. 5.1.2: the clockwise jog compared with the straight one (both one stride, no load).
name: straight_vs_cw
description: >-
  Straight against clockwise jogging (curve radius 1.5 m), one-stride formulation, 2 m/s, no load (thesis
  sec. 5.1.2): CW motion slices (Figure 5.3), hip and knee torques (Figure 5.4), vertical, fore-aft and
  lateral GRF in body weights (Figures 5.5, 5.6, 5.7), hip and knee angles (Figure 5.8, captioned as torques
  in the thesis).
base_task: ../tasks/straight_stride.yaml
thesis_figures:
  joint_torques: "5.4"
  grf: "5.5, 5.6, 5.7"
  joint_angles: "5.8"
  slices: "5.3 (CW)"
cases:
  - name: straight
    label: straight
  - name: cw
    label: CW, R = 1.5 m
    overrides: {path: cw, radius_m: 1.5}
