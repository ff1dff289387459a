# The thesis's straight jog, one stride (thesis ch. 4, "Straight jogging: one-stride formulation"): the default
# task. Every field is spelled out; each equals the schema default (jog_msgs_py/task.py, schema_table()).
# Run it with `jog-predict solve config/tasks/straight_stride.yaml --out bags/`; vary it with --set, e.g.
# `--set loads.backpack_kg=18.14` (the thesis's 40 lb study) or `--set loads.backpack_kg=36.29` (80 lb).

id: straight_stride           # names the bag (bags/straight_stride/); rule: bag/writer.py validate_bag_id
gait: jog                     # thesis ch. 1.1 / 4: jogging, fore-foot strike, reduced double support (config/gait.yaml)
formulation: stride           # thesis ch. 4: one stride, T = 2 L / v (ch. 3's "step" solves one left step)
path: straight                # thesis sec. 4.1.1: "Santos jogs towards the marker on a straight path"
speed_mps: 2.0                # thesis sec. 4.1.2: v = 2 m/s (config/gait.yaml defaults.speed_mps)
step_length_m: null           # null: Bruderlin & Calvert (1996), thesis eq. 4.1 -> 0.6974 m at 2 m/s, H = 1.8 m
skill_level: 0.0              # eq. 4.1 "level", -0.001 (poor) .. +0.001 (skilled); the thesis uses the average
radius_m: 1.5                 # thesis ch. 5.1 / 5.2: R = 1.5 m of the curved paths (unused on a straight path)
marker:                       # config/gait.yaml defaults.marker_xy_m: the thesis gives no distance (assumption);
  x: 10.0                     #   one stride needs only the direction, +x of world (REP-103, forward)
  y: 0.0                     #   (10 m ahead: assumption)
subject:                      # SANTOS (config/model_geometry.yaml reference)
  stature_m: 1.80             # not stated by the thesis; 1.8 m is eq. 4.1's normalising height
  mass_kg: 83.26              # thesis sec. 3.2.1: body weight 816.78 N / 9.81 m/s^2
  sex: male                   # de Leva (1996) male tables
  strength_scale: 1.0         # x config/torque_limits.yaml's strengths (the thesis states none)
loads:                        # external loads carried as rigid bodies (jog_prediction.model.Loads)
  backpack_kg: 0.0            # thesis ch. 4 base case: no backpack (load studies: 40 lb = 18.14 kg, 80 lb = 36.29 kg)
  left_hand_kg: 0.0           # the thesis's gun in the left hand has no stated mass: 0 (no hand load) by default
solver:                       # the solve (the other settings: config/solver.yaml)
  max_time_s: 1800.0          # config/solver.yaml ipopt.max_wall_time_s
  tolerance: 1.0e-4           # config/solver.yaml ipopt.tol (the thesis's 1e-3 with SNOPT is the loosest allowed)
  control_points: 15          # thesis ch. 2.2 has 9; 15 holds the feet at every sample (config/solver.yaml)
  nodes: 21                   # config/solver.yaml formulation.nodes (assumption there)
