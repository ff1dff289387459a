"""The walking baseline (thesis sec. 4.2): the 0.8 m/s walk with L = 0.5 m solved through the CLI, audited from its
bag, and compared with the session's jog (conftest.py ``solved``): the thesis's hypothesis test sets the two side
by side. Walking's heel strike needs the contact_order rows (docs/formulation.md, "The walking baseline")."""
from __future__ import annotations


import numpy as np
import pytest

from jog_prediction.analysis import audit_motion, motion_metrics
from jog_prediction.bag import read_motion
from solves import solve_thesis_task



@pytest.fixture(scope="module")
def walked(tmp_path_factory):
    out = tmp_path_factory.mktemp("walk")
    summary, _ = solve_thesis_task(out, "gait=walk", "speed_mps=0.8", "step_length_m=0.5", "id=walk")
    return summary, read_motion(out / "walk")


def test_the_walk_passes_the_audit_at_every_sample(walked):
    _, motion = walked
    report = audit_motion(motion, periodicity="stride")
    assert report.passed, report.text()
    assert motion.duration_s == pytest.approx(2 * 0.5 / 0.8, rel=1e-6)  # T = 2 L / v


def test_walking_has_long_double_supports_and_lower_peak_forces_than_jogging(solved, walked):
    _, jog, _, _ = solved
    _, walk = walked
    mj, mw = motion_metrics(jog), motion_metrics(walk)
    bw = walk.body_weight_n
    # A foot counts as on the ground from 2 % BW here, not the metrics' 5 %: after its heel strike the new foot
    # carries 3-4.5 % BW for ~0.1 s before it takes the load (docs/formulation.md, "The walking baseline": the
    # deferred loading response), which at 5 % leaves 9 % of the stride in double support and 55 % in stance.
    on = {s: np.asarray(getattr(walk, f"grf_{s}"))[:, 2] > 0.02 * bw for s in ("left", "right")}
    assert np.mean(on["left"] & on["right"]) > 0.20  # config/gait.yaml: 24 % of the stride (jogging: 0.5 %)
    for side in ("left", "right"):
        assert np.mean(on[side]) > 0.58 > mj["grf"][side]["stance_fraction"]  # config/gait.yaml: 62 % (jog 50 %)
        assert mw["grf"][side]["vertical_peak_bw"] < mj["grf"][side]["vertical_peak_bw"] - 0.1


def test_the_walks_vertical_force_has_two_humps_with_a_low_between_at_every_sample(walked):
    """stance_load_shape (config/solver.yaml): each foot's load rises through its loading response, falls to a
    mid-stance low, rises to a second hump and falls through the other double support; checked on the bag's
    samples (between the nodes too), where the rows hold only at the nodes."""
    _, walk = walked
    met = motion_metrics(walk)
    for side in ("left", "right"):
        g = met["grf"][side]
        assert g["vertical_peaks"] == 2, g
        assert g["vertical_dip_bw"] is not None and g["vertical_dip_bw"] < g["vertical_peak_bw"] - 0.1
