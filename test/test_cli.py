"""The command-line programs as a user runs them: exit codes, the JSON summary as the last stdout line,
clear reasons on failure, no bag written for a failed solve, and jog-analyze flagging inconsistent physics."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from jog_prediction.bag import write_motion_bag
from jog_prediction.model import build_human_model
from jog_prediction.motion import Motion, SolveSummary

BIN = Path(sys.executable).parent
TASK = Path(__file__).resolve().parents[1] / "config" / "tasks" / "straight_stride.yaml"


def _run(*args, cwd):
    return subprocess.run([str(BIN / args[0]), *args[1:]], capture_output=True, text=True, cwd=cwd, timeout=300,
                          env={**os.environ, "JOG_PREDICTION_CACHE": str(Path(cwd) / "cache")})


def test_invalid_task_names_the_field_and_exits_2(tmp_path):
    r = _run("jog-predict", "solve", TASK, "--set", "subject.mass_kg=500", "--out", tmp_path / "bags", cwd=tmp_path)
    assert r.returncode == 2
    last = json.loads(r.stdout.strip().splitlines()[-1])
    assert last["success"] is False and last["field"] == "subject.mass_kg"
    assert "subject.mass_kg" in r.stderr
    assert not (tmp_path / "bags").exists()


def test_unimplemented_formulation_fails_with_a_reason(tmp_path):
    r = _run("jog-predict", "solve", '{"id": "step1", "formulation": "step", "path": "cw"}', "--out", tmp_path / "bags",
             cwd=tmp_path)
    assert r.returncode == 1
    last = json.loads(r.stdout.strip().splitlines()[-1])
    assert last["id"] == "step1" and last["success"] is False and "not implemented" in last["message"]


def test_timed_out_solve_fails_with_the_solvers_reason_and_writes_no_bag(tmp_path):
    r = _run("jog-predict", "solve", TASK, "--set", "solver.max_time_s=2", "--set", "solver.nodes=5",
             "--out", tmp_path / "bags", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    last = json.loads(r.stdout.strip().splitlines()[-1])
    assert last["success"] is False and "time limit" in last["message"] and "IPOPT" in last["message"]
    assert "iteration" in r.stderr  # progress was shown
    assert not (tmp_path / "bags" / "straight_stride").exists()


def test_jog_analyze_flags_a_bag_whose_physics_do_not_add_up(tmp_path):
    """A motion whose torques and wrenches were made up (zeros) must fail the audit in jog-analyze."""
    human = build_human_model()
    n = 41
    t = np.linspace(0.0, 0.4, n)
    q = np.tile(human.standing_configuration(), (n, 1))
    q[:, 0] = 2.0 * t
    zeros = np.zeros((n, 55))
    summary = SolveSummary("madeup", True, "", {"tracking": 0.0, "effort": 0.0}, 0.0, 0, 0.0)
    motion = Motion("madeup", human.dof_names, t, q, zeros + 0.0, zeros, zeros, np.zeros((n, 6)),
                    np.zeros((n, 6)), np.full((n, 3), np.nan), human.to_urdf(), human.body_weight_n, summary)
    bag = write_motion_bag(motion, tmp_path / "bags", 1_000_000_000)
    r = _run("jog-analyze", str(bag), "--json", "--periodicity", "none", cwd=tmp_path)
    assert r.returncode == 1, r.stderr
    rep = json.loads(r.stdout)["madeup"]
    assert rep["audit"]["passed"] is False
    failed = {c["name"] for c in rep["audit"]["checks"] if not c["passed"]}
    assert "residual_force" in failed  # nobody holds the body up
    r = _run("jog-analyze", str(bag), "--plots", tmp_path / "plots", "--periodicity", "none", cwd=tmp_path)
    assert "AUDIT FAILED" in r.stdout
    assert any(p.suffix == ".png" for p in (tmp_path / "plots").iterdir())


def test_keep_failed_writes_a_motion_that_fails_the_audit_apart(tmp_path, monkeypatch, capsys):
    """A converged motion that fails the physics audit is no result: exit 1 and no bag, and with --keep-failed
    its bag under OUT/audit_failed/<id>/ for diagnosis, its recorded result saying success false and why."""
    from jog_prediction import pipeline
    from jog_prediction.analysis.audit import audit_motion
    from jog_prediction.bag import read_motion
    from jog_prediction.cli import predict as cli
    from jog_prediction.motion import SolveStage
    from jog_prediction.solver.ipopt import StrideSolution

    def converged_at_the_initial_guess(problem, progress=None, max_wall_time_s=None, warm=None, refine=None):
        # a between-node refinement (pipeline.predict) converges at the same point: the audit fails the same way
        stage = SolveStage("stand-in", {"tracking": 0.5, "effort": 0.5}, True, "Solve_Succeeded", 1, 1.0, 0.0, 0.0)
        return StrideSolution(problem.x0.copy() if refine is None else refine.x.copy(), SolveSummary("", True, "", {"tracking": 0.0, "effort": 0.0}, 0.0,
                                                               1, 1.0, (stage,), extra={"cached_start": "none"}))

    monkeypatch.setattr(pipeline, "solve_stride", converged_at_the_initial_guess)
    args = ["solve", str(TASK), "--set", "id=unaudited", "--set", "solver.nodes=5", "--set", "solver.control_points=6",
            "--out", str(tmp_path / "bags"), "--no-cache"]
    assert cli.main(args) == 1
    last = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert last["success"] is False and "the physics audit fails" in last["message"] and last["bag_path"] is None
    assert not (tmp_path / "bags").exists()
    assert cli.main(args + ["--keep-failed"]) == 1
    out, err = capsys.readouterr()
    last = json.loads(out.strip().splitlines()[-1])
    bag = tmp_path / "bags" / "audit_failed" / "unaudited"
    assert last["success"] is False and "the physics audit fails" in last["message"] and last["bag_path"] == str(bag)
    assert f"jog-analyze {bag}" in err and not (tmp_path / "bags" / "unaudited").exists()
    assert "the audit failed (" in err and "dynamic nodes added at t = " in err  # the refinement's line
    rec = read_motion(bag)
    assert rec.result["success"] is False and rec.result["message"] == last["message"]
    assert not audit_motion(rec, periodicity="stride").passed
