"""Session-wide fixtures: an isolated solution cache, and the one real solve of the thesis task.

The solve is shared by test_solve.py (physics recomputed from its bag) and test_planner_node.py (the same task
through the node, which then starts from this solve's stored solution).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from jog_msgs_py.task import thesis_task_path
from jog_prediction.bag import read_motion

BIN = Path(sys.executable).parent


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
    proc = subprocess.run([str(BIN / "jog-predict"), "solve", str(thesis_task_path()), "--out", str(out)],
                          capture_output=True, text=True, timeout=3600, cwd=out)
    lines = proc.stdout.strip().splitlines()
    assert lines, f"jog-predict printed nothing; stderr tail:\n{proc.stderr[-3000:]}"
    summary = json.loads(lines[-1])
    assert proc.returncode == 0 and summary["success"], (
        f"the thesis task did not solve: {summary.get('message')}\nstderr tail:\n{proc.stderr[-3000:]}")
    assert "cached solution" not in proc.stderr, "the session's first solve started from a cached solution"
    bag = out / "straight_stride"
    return summary, read_motion(bag), bag, proc.stderr


