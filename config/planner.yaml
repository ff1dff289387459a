# Parameters of the ROS node `planner_node` (default name `jog_planner`), interfaces.md "Node planner_node".
# The node reads this file for its defaults; any entry can be overridden at start-up with
# `--ros-args -p name:=value` or with a file of the same layout: `--ros-args --params-file FILE`.
/**:
  ros__parameters:
    bag_dir: "bags"          # where bags land, as bags/<task id>/; relative paths are relative to the node's
                             # working directory (interfaces.md: bags/ of the package's working dir)
    record: true             # write every solved motion as a rosbag2 (MCAP) bag with write_motion_bag
    sample_rate_hz: 200.0    # rate of the published / recorded samples; interfaces.md requires >= 100 Hz
                             # (config/solver.yaml sampling.rate_hz is 200: no resampling at the default)
    max_solve_time_s: 1800.0  # cap on a task's solver.max_time_s (config/solver.yaml ipopt.max_wall_time_s)
    warm_up: true            # at start-up, before subscribing, build the default subject's model, node functions
                             # and their derivatives (~1 s), so that a request waits for its solve alone
                             # (bench/node_latency.py)
    queue_size: 4            # tasks that may wait behind the running one; one more is rejected "queue full"
    default_subject:         # the subject of a task that does not give one (SANTOS, config/model_geometry.yaml)
      stature_m: 1.80        # m; eq. 4.1's normalising height (the thesis does not state SANTOS's stature)
      mass_kg: 83.26         # kg; thesis sec. 3.2.1: body weight 816.78 N / 9.81 m/s^2
      sex: "male"            # de Leva (1996) male segment tables
      strength_scale: 1.0    # every torque limit x this (task subject.strength_scale; 1: config/torque_limits.yaml)
