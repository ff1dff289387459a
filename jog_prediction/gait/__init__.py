"""Gait plan of the jogging task: step length and duration (thesis eq. 3.1 / 4.1), contact schedule and foot
placements along the straight path toward the marker or the clockwise / counter-clockwise curve (thesis ch. 5).
See docs/gait.md."""
from .contacts import ContactPattern, FootContact, Phase, StanceSubphase, contact_schedule
from .feet import FootLayout, point_frame, sole_frame
from .path import (
    FootPose,
    contact_point_xy,
    curve_point_xy,
    curved_path,
    foot_poses,
    foot_yaw_increment_rad,
    step_arc_length_m,
    straight_path,
)
from .plan import (
    ContactPoint,
    Foothold,
    GaitConfig,
    GaitPlan,
    bruderlin_calvert_step_length_m,
    load_gait_config,
    make_gait_plan,
    step_time_s,
    steps_to_marker,
    stride_distance_m,
    stride_time_s,
)

__all__ = [
    "ContactPattern", "ContactPoint", "FootContact", "FootLayout", "FootPose", "Foothold", "GaitConfig", "GaitPlan",
    "Phase", "StanceSubphase", "bruderlin_calvert_step_length_m", "contact_point_xy", "contact_schedule",
    "curve_point_xy", "curved_path", "foot_poses", "foot_yaw_increment_rad", "load_gait_config", "make_gait_plan",
    "point_frame", "sole_frame", "step_arc_length_m", "step_time_s", "steps_to_marker", "straight_path",
    "stride_distance_m", "stride_time_s",
]
