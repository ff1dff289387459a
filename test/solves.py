"""The suite's real solves run the program a user runs: `jog-predict solve` of the thesis task, with overrides."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from jog_msgs_py.task import thesis_task_path

BIN = Path(sys.executable).parent


def solve_thesis_task(out: Path, *sets: str) -> tuple[dict, str]:
    """`jog-predict solve` of the thesis task into ``out`` with ``--set`` each of ``sets`` (KEY=VALUE): (the JSON
    summary it printed last, its stderr). Fails the calling test, with stderr's tail, unless it solved."""
    args = [a for s in sets for a in ("--set", s)]
    proc = subprocess.run([str(BIN / "jog-predict"), "solve", str(thesis_task_path()), "--out", str(out), *args],
                          capture_output=True, text=True, timeout=3600, cwd=out)
    lines = proc.stdout.strip().splitlines()
    assert lines, f"jog-predict {' '.join(args)} printed nothing; stderr tail:\n{proc.stderr[-3000:]}"
    summary = json.loads(lines[-1])
    assert proc.returncode == 0 and summary["success"], (
        f"jog-predict {' '.join(args)} did not solve: {summary.get('message')}\nstderr tail:\n{proc.stderr[-3000:]}")
    return summary, proc.stderr
