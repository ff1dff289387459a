"""Session-wide fixtures: an isolated solution cache, and the one real solve of the thesis task.

The solve is shared by test_solve.py (physics recomputed from its bag) and test_planner_node.py (the same task
through the node, which then starts from this solve's stored solution).
"""
from __future__ import annotations

import os

import pytest

from jog_prediction.bag import read_motion
from solves import solve_thesis_task



@pytest.fixture(scope="session", autouse=True)
def solution_cache(tmp_path_factory):
    """Every process of the suite (CLIs, nodes) stores and finds solutions here, never in the user's cache:
    the session's first solve of a task is a full solve."""
    root = tmp_path_factory.mktemp("cache")
    old = os.environ.get("JOG_PREDICTION_CACHE")
    os.environ["JOG_PREDICTION_CACHE"] = str(root)
    yield root
    if old is None:
        os.environ.pop("JOG_PREDICTION_CACHE", None)
    else:
        os.environ["JOG_PREDICTION_CACHE"] = old


@pytest.fixture(scope="session")
def solved(tmp_path_factory):
    """(the JSON summary printed last, the recorded motion, the bag directory, stderr) of one solve."""
    out = tmp_path_factory.mktemp("solve")
    summary, stderr = solve_thesis_task(out)
    assert "cached solution" not in stderr, "the session's first solve started from a cached solution"
    bag = out / "straight_stride"
    return summary, read_motion(bag), bag, stderr


