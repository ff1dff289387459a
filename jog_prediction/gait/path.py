"""Foot placements along the path: the pose of each stance foot's sole frame on the ground, and the world
position of its contact points (thesis sec. 5.1.1.2).

Step index 0 is the first left foot strike of the plan, at the start point offset laterally; odd indices are
right feet, even ones left feet; negative indices are feet that were placed before the plan starts (the trailing
foot still on the ground at t = 0). Paths (``PATHS``):

* ``straight``: the feet one step length L apart along a line from the origin (``straight_path``);
* ``cw`` / ``ccw``: the feet along a circle of radius R (thesis ch. 5.1 / 5.2, eq. 5.1-5.4, ``curved_path``).
  Clockwise seen from above (+z toward the viewer) turns right: negative yaw rate, the circle's centre (the
  marker the thesis's subject jogs around) on the right; counter-clockwise turns left, centre on the left.

All positions are in the REP-103 world frame (x forward at the start, y left, z up; yaw about +z, CCW positive).
The thesis writes eq. 5.4 in its own axes (z forward, x lateral); ``_thesis_to_world`` is the one place that
converts (docs/gait.md, "Curved paths").
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

SIDE_OF_PARITY = ("left", "right")  # step index even -> left, odd -> right

# Turn direction of each path: the sign of its yaw rate about +z (REP-103: CCW positive).
PATH_TURN = {"straight": 0, "cw": -1, "ccw": +1}
PATHS = tuple(PATH_TURN)
CURVED_PATHS = ("cw", "ccw")
PLANNED_PATHS: tuple[str, ...] = ()  # paths named by the task schema but not planned yet: none since ch. 5 is in


@dataclass(frozen=True)
class FootPose:
    """Where one foot stands: its sole frame's world position on the ground and its yaw (rad, about +z)."""

    side: str
    step_index: int
    x_m: float
    y_m: float
    yaw_rad: float


def side_of_step(step_index: int) -> str:
    return SIDE_OF_PARITY[step_index % 2]


def contact_point_xy(pose: FootPose, local_x_m: float, local_y_m: float = 0.0) -> tuple[float, float]:
    """World (x, y) of a foot point given in the sole frame: r_p = r_1 + A_1 r_1p (thesis eq. 5.3).

    Eq. 5.4 is the same product in the thesis's axes for the curved path's r_1 (``curve_point_xy``).
    """
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    return (pose.x_m + c * local_x_m - s * local_y_m, pose.y_m + s * local_x_m + c * local_y_m)


def straight_path(step_length_m: float, heading_rad: float, half_separation_m: float,
                  step_indices: Iterable[int]) -> tuple[FootPose, ...]:
    """Feet on both sides of a straight line from the origin along ``heading_rad``, one step length apart.

    The left feet stand half_separation_m to the left of the line, the right feet as far to its right; the feet
    point along the line.
    """
    dx, dy = math.cos(heading_rad), math.sin(heading_rad)
    nx, ny = -dy, dx  # to the left of the direction of travel
    poses = []
    for k in step_indices:
        side = side_of_step(k)
        lateral = half_separation_m if side == "left" else -half_separation_m
        along = k * step_length_m
        poses.append(FootPose(side, k, along * dx + lateral * nx, along * dy + lateral * ny, heading_rad))
    return tuple(poses)


# ---- curved paths (thesis ch. 5) ---------------------------------------------------------------------------
def foot_yaw_increment_rad(step_length_m: float, radius_m: float) -> float:
    """theta = 2 asin(L / 2R) (thesis eq. 5.2): the angle at the circle's centre between two successive path
    points one chord L apart (eq. 5.1), and so the change of foot yaw from one step to the next.

    At the thesis's R = 1.5 m, L = 0.55 m this is 0.3688 rad = 21.13 deg, not the "approximately 30 degrees"
    the thesis states (30 deg would need L = 2R sin 15 deg = 0.776 m); we keep what the equation gives.
    """
    if not radius_m > 0.5 * step_length_m:
        raise ValueError(f"radius_m must exceed half the step length ({0.5 * step_length_m:.4f} m): "
                         f"eq. 5.2 theta = 2 asin(L / 2R) is undefined for R <= L / 2, got {radius_m!r}")
    return 2.0 * math.asin(step_length_m / (2.0 * radius_m))


def step_arc_length_m(step_length_m: float, radius_m: float) -> float:
    """Distance the path's centreline (the pelvis's track) covers in one step on the circle: the arc R theta
    between two path points one chord L apart (> L; -> L as R -> infinity)."""
    return radius_m * foot_yaw_increment_rad(step_length_m, radius_m)


def _thesis_to_world(heading_rad: float, turn: int, z_m: float, x_m: float) -> tuple[float, float]:
    """The one conversion from the thesis's start frame to the world (REP-103).

    Eq. 5.4 is written in the thesis's horizontal axes at the start: z forward (along the start heading) and
    x lateral with the circle's centre at +x (its first component 2R sin^2(theta/2) >= 0). So +x is the side
    the path turns to: left for ccw, right for cw. With d = (cos psi, sin psi) the start heading and
    n = (-sin psi, cos psi) its left normal: world = z d + turn x n (turn = +1 ccw, -1 cw).
    """
    if turn not in (-1, 1):
        raise ValueError(f"turn must be +1 (ccw) or -1 (cw), got {turn!r}")
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return (z_m * c - turn * x_m * s, z_m * s + turn * x_m * c)


def curve_point_xy(radius_m: float, angle_rad: float, heading_rad: float, turn: int,
                   ahead_m: float = 0.0, left_m: float = 0.0) -> tuple[float, float]:
    """World (x, y) of a point of the foot whose local frame sits on the circle at ``angle_rad`` from the start
    (thesis eq. 5.4), ``ahead_m`` along the foot and ``left_m`` to its left (world sense) in that local frame.

    Eq. 5.4 with theta = angle: r_p = [2R sin(a/2) cos(a/2) + z1p cos a - x1p sin a,
                                       2R sin(a/2) sin(a/2) + z1p sin a + x1p cos a]   (z, x: thesis axes)
    The first terms are r_1, the chord 2R sin(a/2) = L (eq. 5.1 for a = theta) at half the angle; the rest is
    A_1 r_1p, the local offset rotated by a. The thesis's x points toward the centre, so a world-left offset
    is x1p = turn * left_m.
    """
    a = angle_rad
    z1p, x1p = ahead_m, turn * left_m
    z = 2.0 * radius_m * math.sin(a / 2) * math.cos(a / 2) + z1p * math.cos(a) - x1p * math.sin(a)
    x = 2.0 * radius_m * math.sin(a / 2) * math.sin(a / 2) + z1p * math.sin(a) + x1p * math.cos(a)
    return _thesis_to_world(heading_rad, turn, z, x)


def curved_path(turn: int, radius_m: float, step_length_m: float, heading_rad: float, half_separation_m: float,
                step_indices: Iterable[int], path_point_x_m: float = 0.0) -> tuple[FootPose, ...]:
    """Feet along a circle of radius R through the origin, tangent there to ``heading_rad``, turning left
    (turn = +1, ccw) or right (-1, cw).

    Step k's path point is on the circle at the centre angle k theta (theta: eq. 5.2), so successive path
    points are one chord L apart (eq. 5.1), and foot k's yaw is heading + turn k theta: each foot's yaw
    increments by theta per step, by 2 theta from one left (or right) foot to the next. The thesis puts the
    foot's local frame (the origin of r_1p in eq. 5.3) on the circle; we put there the foot point at
    ``path_point_x_m`` along the foot from the sole frame (the configured heel, mid-foot or toe), offset by
    half_separation_m to the foot's side as on the straight path (the thesis's feet have no step width). The
    sole frame follows from eq. 5.4 with r_1p = (-path_point_x_m, side offset).
    """
    theta = foot_yaw_increment_rad(step_length_m, radius_m)
    poses = []
    for k in step_indices:
        side = side_of_step(k)
        lateral = half_separation_m if side == "left" else -half_separation_m
        x, y = curve_point_xy(radius_m, k * theta, heading_rad, turn, -path_point_x_m, lateral)
        poses.append(FootPose(side, k, x, y, heading_rad + turn * k * theta))
    return tuple(poses)


def foot_poses(path: str, step_length_m: float, heading_rad: float, half_separation_m: float,
               step_indices: Iterable[int], radius_m: float | None = None,
               path_point_x_m: float = 0.0) -> tuple[FootPose, ...]:
    """The foot poses of ``path``; radius_m and path_point_x_m are used by the curved paths only."""
    if path not in PATH_TURN:
        raise ValueError(f"path must be one of {PATHS}, got {path!r}")
    if path == "straight":
        return straight_path(step_length_m, heading_rad, half_separation_m, step_indices)
    if radius_m is None:
        raise ValueError(f"radius_m is required on the curved path {path!r}")
    return curved_path(PATH_TURN[path], radius_m, step_length_m, heading_rad, half_separation_m, step_indices,
                       path_point_x_m)
