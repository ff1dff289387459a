"""Where the feet's contact points sit, as the gait plan needs them: relative to each sole frame, and how far
apart the two feet stand.

The numbers are the human model's (``jog_prediction.model``): the sole frame lies on the ground under the ankle
joint centre, the heel, mid-foot and toe points (thesis Fig. 5.1) on the sole's midline. ``from_model`` reads
them from a built model; ``from_config`` computes the same values from config/model_geometry.yaml and the de
Leva foot length without building it (no pinocchio needed), so a plan can be made before the model exists.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import yaml

from ..resources import config_path, read_parsed

if TYPE_CHECKING:  # building the model needs pinocchio; the plan does not
    from ..model.builder import HumanModel

SIDES = ("left", "right")
POINTS = ("heel", "midfoot", "toe")


def point_frame(side: str, point: str) -> str:
    """Model frame of a contact point, e.g. ("left", "toe") -> "l_toe" (the builder's naming)."""
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}, got {side!r}")
    if point not in POINTS:
        raise ValueError(f"point must be one of {POINTS}, got {point!r}")
    return f"{side[0]}_{point}"


def sole_frame(side: str) -> str:
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}, got {side!r}")
    return f"{side[0]}_sole"


@dataclass(frozen=True)
class FootLayout:
    """Foot geometry in the sole frame (x forward along the foot, y to the left), metres.

    ``half_separation_m`` is the lateral distance of each sole frame from the body's midline in the standing
    posture (the hip joint half-separation in our model, whose legs hang straight down).
    """

    half_separation_m: float
    points_x_m: tuple[tuple[str, float], ...]  # (point, x along the foot from the sole frame), same on both feet
    foot_length_m: float
    foot_width_m: float

    def __post_init__(self) -> None:
        if not self.half_separation_m > 0.0:
            raise ValueError(f"half_separation_m must be > 0, got {self.half_separation_m!r}")
        names = tuple(p for p, _ in self.points_x_m)
        if sorted(names) != sorted(POINTS):
            raise ValueError(f"points_x_m must give each of {POINTS} once, got {names}")

    def point_x_m(self, point: str) -> float:
        for p, x in self.points_x_m:
            if p == point:
                return x
        raise ValueError(f"point must be one of {POINTS}, got {point!r}")

    @classmethod
    def from_model(cls, human: "HumanModel") -> "FootLayout":
        """Read the layout from the built model's frames in its standing posture."""
        import pinocchio as pin

        model = human.model
        data = model.createData()
        pin.framesForwardKinematics(model, data, human.standing_configuration())

        def world(frame: str):
            return data.oMf[human.frame_id(frame)].translation

        left = human.feet["left"]
        sole = world(left.sole_frame)
        points = []
        for point, frame in zip(POINTS, left.contact_frames):
            if not frame.endswith(point):
                raise ValueError(f"unexpected contact frame order in the model: {left.contact_frames}")
            points.append((point, float(world(frame)[0] - sole[0])))
        mid_y = 0.5 * (world(left.sole_frame)[1] + world(human.feet["right"].sole_frame)[1])
        return cls(float(sole[1] - mid_y), tuple(points), float(left.length_m), float(left.width_m))

    @classmethod
    def from_config(cls, stature_m: float, sex: str = "male") -> "FootLayout":
        """The layout the model builder would produce for this stature, from the same configuration."""
        from ..model.anthropometry import segment_table

        cfg = read_parsed(config_path("model_geometry.yaml"), yaml.safe_load, "yaml")

        def val(*keys: str) -> float:
            node = cfg
            for k in keys:
                node = node[k]
            return float(node["value"] if isinstance(node, dict) else node)

        # Mass does not change segment lengths; the reference mass only satisfies segment_table's signature.
        foot_length = segment_table(stature_m, float(cfg["reference"]["mass_kg"]), sex)["foot"].length_m
        ankle = val("foot", "ankle_joint_from_heel_foot")
        points = tuple(
            (p, (val("foot", f"{p}_contact_from_heel_foot") - ankle) * foot_length) for p in POINTS
        )
        return cls(val("lateral", "hip_joint_half_separation_H") * stature_m, points, foot_length,
                   val("lateral", "foot_width_H") * stature_m)
