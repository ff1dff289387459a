# The thesis's gun in the left hand (sec. 4.1.1: "Santos carries a gun in his left hand"), one-stride
# formulation, straight path. Run it with `jog-study run straight_stride_hand_load --out studies/`.
# The thesis states neither the gun's mass nor its shape, and shows no jog without it: its straight-stride
# figures (4.1-4.6, the jog) are the jog with the gun. This study sets the gun against no load.
name: straight_stride_hand_load
description: >-
  Straight jogging, one-stride formulation, at 2 m/s: no load against the gun held in the left hand (thesis
  sec. 4.1.1, the task of Figures 4.1-4.6, whose jog carries it), an assumed 3.4 kg carbine held as a rod
  along the hand (config/model_geometry.yaml loads.left_hand): hip and knee torques (Figure 4.2's jog),
  vertical, fore-aft and lateral GRF in body weights (Figures 4.3, 4.4, 4.5), hip and knee angles (Figure
  4.6), and the left arm's torques, which the load changes most.
base_task: ../tasks/straight_stride.yaml
thesis_figures:
  joint_torques: "4.2"
  grf: "4.3, 4.4, 4.5"
  joint_angles: "4.6"
  slices: "4.1"
cases:
  - name: no_load
    label: no load
  - name: left_hand_gun
    label: 3.4 kg gun, left hand
    # assumption: an M4 carbine with a loaded 30-round magazine, 7.5 lb = 3.4 kg (US Army; the thesis's
    # Santos is a soldier's model and states no mass)
    overrides: {loads: {left_hand_kg: 3.4}}
