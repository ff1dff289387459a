"""Studies (config/studies/, jog_prediction/studies/, jog-study): the study files, their checks, the runner's
handling of cases that fail, time out or crash, and one real study run through the CLI.

The runner tests put a stand-in for jog-predict in its place (RunOptions.command): a small script that
behaves per case id (sleeps, crashes, fails, writes a made-up bag), so that every outcome is exercised in
seconds. The last test runs the real thing: the thesis task (solved once for the session by conftest.py's
``solved``, so found in the solution cache) beside a case that cannot validate, two at a time.
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from jog_msgs_py.task import load_task
from jog_prediction.studies.runner import RunOptions, run_cases, run_study
from jog_prediction.studies.study import StudyError, load_study, override_text, shipped_studies

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
TASK = REPO / "config" / "tasks" / "straight_stride.yaml"
# The thesis's list of figures: 3.1-3.12 (ch. 3), 4.1-4.12 (ch. 4), 5.1-5.24 (ch. 5); 3.1, 5.1 and 5.2
# illustrate the formulation, the others are results, and each result figure belongs to a result set.
THESIS_FIGURES = {f"3.{i}" for i in range(1, 13)} | {f"4.{i}" for i in range(1, 13)} | \
    {f"5.{i}" for i in range(1, 25)}
RESULT_FIGURES = THESIS_FIGURES - {"3.1", "5.1", "5.2"}
FIGURE_NUMBER = re.compile(r"\b([345]\.\d+)\b")


def _study(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text).replace("BASE", str(TASK)))
    return p


GOOD = """\
name: demo
description: a small study (Figure 4.7)
base_task: BASE
cases:
  - name: a
  - name: b
    overrides: {loads: {backpack_kg: 18.14}}
"""


# ---- the shipped study files --------------------------------------------------------------------------
def test_every_shipped_study_loads_and_its_cases_are_valid_tasks():
    files = shipped_studies()
    names = {p.stem for p in files}
    assert {"straight_stride_loads", "straight_step_loads", "cw_stride_loads", "ccw_stride_loads",
            "straight_vs_cw", "straight_vs_ccw", "jog_vs_walk", "step_jog_vs_walk"} <= names
    for p in files:
        st = load_study(p)
        assert st.name == p.stem, f"{p}: the name should be the file's (jog-study run NAME finds it so)"
        assert st.base_task.is_file() and len(st.cases) >= 2
        for case in st.cases:
            task = st.case_task(case)  # valid, even where the solver lacks the formulation or path yet
            assert task.id == case.name


def test_the_studies_cite_real_thesis_figures_and_cover_every_result_figure():
    cited: set[str] = set()
    for p in shipped_studies():
        st = load_study(p)
        in_text = set(FIGURE_NUMBER.findall(st.description))
        assert in_text, f"{p}: the description names no thesis figure"
        assert in_text <= THESIS_FIGURES, f"{p}: no such thesis figure {sorted(in_text - THESIS_FIGURES)}"
        assert {"joint_torques", "grf", "joint_angles"} <= {k for k, _ in st.thesis_figures}, p
        for key, ref in st.thesis_figures:
            nums = set(FIGURE_NUMBER.findall(ref))
            assert nums and nums <= THESIS_FIGURES and nums <= in_text, (p, key, ref)
            cited |= nums
    assert RESULT_FIGURES <= cited, f"result figures no study reproduces: {sorted(RESULT_FIGURES - cited)}"


def test_the_load_studies_carry_40_and_80_lb():
    st = load_study("straight_stride_loads")  # a shipped study by name
    loads = [load_task(st.base_task, st.set_arguments(c)).loads.backpack_kg for c in st.cases]
    assert loads == pytest.approx([0.0, 40 * 0.45359237, 80 * 0.45359237], abs=0.01)


# ---- loading and checking a study file ------------------------------------------------------------------
@pytest.mark.parametrize("text,field", [
    (GOOD.replace("name: demo\n", ""), "name"),
    (GOOD.replace("name: demo", "name: two words"), "name"),
    (GOOD.replace("name: demo", "name: demo\nname: again"), "name"),  # a key given twice
    (GOOD + "casez: []\n", "casez"),
    (GOOD.replace("description: a small study (Figure 4.7)", "description: ''"), "description"),
    (GOOD.replace("base_task: BASE", "base_task: no/such/task.yaml"), "base_task"),
    (GOOD.split("cases:")[0] + "cases: []\n", "cases"),
    (GOOD.replace("  - name: a\n", "  - name: a\n    overide: {}\n"), "cases[0].overide"),
    (GOOD.replace("  - name: b\n", "  - name: a\n"), "cases[1].name"),
    (GOOD.replace("backpack_kg: 18.14", "backpak_kg: 18.14"), "cases[1].overrides.loads.backpak_kg"),
    (GOOD.replace("{loads: {backpack_kg: 18.14}}", "{loads: 5}"), "cases[1].overrides.loads"),
    (GOOD.replace("{loads: {backpack_kg: 18.14}}", "{speed_mps: [1, 2]}"), "cases[1].overrides.speed_mps"),
    (GOOD.replace("{loads: {backpack_kg: 18.14}}", "{id: other}"), "cases[1].overrides.id"),
    (GOOD.replace("{loads: {backpack_kg: 18.14}}", "{loads: {backpack_kg: 1}, loads.backpack_kg: 2}"),
     "cases[1].overrides.loads.backpack_kg"),
    (GOOD.replace("  - name: a\n", "  - name: a\n    expected_failure: ''\n"), "cases[0].expected_failure"),
    (GOOD.replace("  - name: a\n", "  - name: a\n    expected_failure: [x]\n"), "cases[0].expected_failure"),
    (GOOD + "overrides: {pace: 3}\n", "overrides.pace"),
    (GOOD + "thesis_figures: {grf: 4.10}\n", "thesis_figures.grf"),  # 4.10 as a number reads 4.1
    (GOOD + "thesis_figures: {torques: '4.7'}\n", "thesis_figures.torques"),
    ("name: [unclosed\n", "<file>"),
    ("- just\n- a list\n", "<file>"),
])
def test_study_errors_name_the_file_and_the_field(tmp_path, text, field):
    p = _study(tmp_path, text)
    with pytest.raises(StudyError) as info:
        load_study(p)
    assert info.value.field == field, str(info.value)
    assert str(info.value).startswith(f"{p}: {field}: ")


def test_a_missing_study_file_is_an_error_naming_it(tmp_path):
    with pytest.raises(StudyError, match="no such study file"):
        load_study(tmp_path / "none.yaml")


def test_overrides_mean_what_set_means(tmp_path):
    p = _study(tmp_path, """\
        name: semantics
        description: overrides (Figure 4.7)
        base_task: BASE
        overrides: {loads.backpack_kg: 5, solver: {tolerance: 1e-4}}
        cases:
          - name: nested
            overrides: {loads: {backpack_kg: 18.14}, subject: {sex: female}}
          - name: dotted
            overrides: {loads.backpack_kg: 18.14, subject.sex: female}
          - name: common
    """)
    st = load_study(p)
    nested, dotted, common = st.cases
    assert st.case_overrides(nested) == st.case_overrides(dotted)  # two spellings, one override
    assert st.set_arguments(nested) == ["id=nested", "loads.backpack_kg=18.14", "solver.tolerance=0.0001",
                                        "subject.sex=female"]
    assert st.case_task(common).loads.backpack_kg == 5.0  # the study's override applies to every case
    task = st.case_task(nested)  # the case's override wins over the study's
    assert task.loads.backpack_kg == 18.14 and task.subject.sex == "female" and task.solver.tolerance == 1e-4
    assert task == load_task(TASK, ["id=nested", "loads.backpack_kg=18.14", "subject.sex=female",
                                    "solver.tolerance=1e-4"])
    assert [override_text(v) for v in (None, True, 3, 0.1, "cw")] == ["null", "true", "3", "0.1", "cw"]


def test_jog_study_refuses_an_invalid_study_before_running_anything(tmp_path):
    p = _study(tmp_path, GOOD.replace("backpack_kg: 18.14", "backpak_kg: 18.14"))
    r = subprocess.run([str(BIN / "jog-study"), "run", str(p), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert str(p) in r.stderr and "cases[1].overrides.loads.backpak_kg" in r.stderr
    assert not (tmp_path / "out").exists()


def test_jog_study_list_shows_every_shipped_study():
    r = subprocess.run([str(BIN / "jog-study"), "list"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    for p in shipped_studies():
        assert p.stem in r.stdout
    assert "not implemented yet" not in r.stdout  # every shipped case is a formulation and path the solver has


# ---- the runner, with a stand-in for jog-predict -------------------------------------------------------------
FAKE = r'''
import json, os, sys, time
from pathlib import Path
args = sys.argv[1:]
sets = dict(a.split("=", 1) for a in args[args.index("solve") + 2:] if "=" in a)
case, out = sets["id"], Path(args[args.index("--out") + 1])
def done(rc, summary):
    print(json.dumps(summary))
    sys.exit(rc)
for i in range(3):
    print(f"[stage] iteration {i}", file=sys.stderr, flush=True)
    time.sleep(0.3)
if case == "slow":
    time.sleep(120)
if case == "crash":
    print("Traceback: boom", file=sys.stderr)
    sys.exit(3)
if case == "fails":
    done(1, {"id": case, "success": False, "message": "stage x: IPOPT Infeasible_Problem_Detected",
             "iterations": 40, "n_constraints": 1200, "n_variables": 825, "solve_time_s": 1.5})
if case == "madeup":  # a bag whose torques and wrenches are made up: it must fail the audit
    import numpy as np
    from jog_prediction.bag import write_motion_bag
    from jog_prediction.model import build_human_model
    from jog_prediction.motion import Motion, SolveSummary
    human = build_human_model()
    n = 41
    t = np.linspace(0.0, 0.4, n)
    q = np.tile(human.standing_configuration(), (n, 1))
    q[:, 0] = 2.0 * t
    z = np.zeros((n, 55))
    s = SolveSummary(case, True, "", {"tracking": 1.0, "effort": 2.0}, 0.0, 7, 1.0, n_constraints=99)
    m = Motion(case, human.dof_names, t, q, z + 0.0, z, z, np.zeros((n, 6)), np.zeros((n, 6)),
               np.full((n, 3), np.nan), human.to_urdf(), human.body_weight_n, s)
    bag = write_motion_bag(m, out, 1_000_000_000, overwrite=True)
    done(0, {"id": case, "success": True, "message": "", "bag_path": str(bag), "iterations": 7,
             "objective_terms": {"tracking": 1.0, "effort": 2.0}, "n_constraints": 99, "n_variables": 825,
             "solve_time_s": 1.0, "peak_grf_bw": {"left": 0.0, "right": 0.0}})
done(2, {"id": case, "success": False, "message": "invalid task: speed_mps: must be ...", "field": "speed_mps"})
'''


@pytest.fixture
def fake(tmp_path):
    script = tmp_path / "fake_predict.py"
    script.write_text(FAKE)
    return (sys.executable, str(script))


def _fake_study(tmp_path, *names):
    cases = "".join(f"  - name: {n}\n" for n in names)
    return load_study(_study(tmp_path, f"name: fake\ndescription: stand-in (Figure 4.7)\nbase_task: BASE\n"
                                       f"cases:\n{cases}", "fake.yaml"))


class Lines(list):
    """The runner's terminal lines, in the order they came (the runner's echo)."""

    def __call__(self, line: str) -> None:
        self.append(line)

    def most_at_once(self) -> int:
        """The most cases running at the same time: between a case's "starting" line and its end line."""
        now = most = 0
        for line in self:
            if re.match(r"\[\w+\] case \d+/\d+ .*: starting$", line):
                now += 1
            elif re.match(r"\[\w+\] case \d+/\d+: ", line):
                now -= 1
            most = max(most, now)
        return most


def test_a_case_that_times_out_or_crashes_is_recorded_and_the_others_go_on(tmp_path, fake):
    st = _fake_study(tmp_path, "slow", "crash", "fails", "invalid")
    lines = Lines()
    t0 = time.perf_counter()
    runs = run_cases(st, tmp_path / "out", RunOptions(jobs=2, timeout_s=4.0, command=fake), echo=lines)
    elapsed = time.perf_counter() - t0
    by = {r.case.name: r for r in runs}
    assert [r.case.name for r in runs] == ["slow", "crash", "fails", "invalid"]  # the study's order
    assert by["slow"].status == "timed_out" and "4 s" in by["slow"].reason
    assert 4.0 <= by["slow"].wall_time_s < 20.0 and elapsed < 30.0  # stopped, not waited for
    assert by["crash"].status == "crashed" and "status 3" in by["crash"].reason and "boom" in by["crash"].reason
    assert by["fails"].status == "failed" and "Infeasible" in by["fails"].reason
    assert by["invalid"].status == "invalid" and by["invalid"].field == "speed_mps"
    assert by["fails"].command[:2] == ("jog-predict", "solve") and "id=fails" in by["fails"].command
    # progress streamed per case, prefixed; never more than --jobs at once
    for name in by:
        assert f"[{name}] [stage] iteration 2" in lines
    assert lines.most_at_once() == 2


def test_one_job_runs_the_cases_one_after_another(tmp_path, fake):
    st = _fake_study(tmp_path, "x1", "x2", "x3")
    lines = Lines()
    runs = run_cases(st, tmp_path / "out", RunOptions(jobs=1, command=fake), echo=lines)
    assert [r.status for r in runs] == ["invalid"] * 3
    assert lines.most_at_once() == 1


def test_a_bag_that_fails_the_audit_is_flagged_in_the_table(tmp_path, fake):
    st = _fake_study(tmp_path, "madeup", "fails")
    result = run_study(st, tmp_path / "out", RunOptions(jobs=2, command=fake), echo=lambda s: None)
    out = tmp_path / "out" / "fake"
    assert not result.passed and result.audits["madeup"].passed is False
    assert "residual_force" in result.audits["madeup"].failed  # nobody holds the made-up body up
    doc = json.loads((out / "summary.json").read_text())
    madeup, fails = doc["cases"]
    assert madeup["status"] == "succeeded" and madeup["audit"]["passed"] is False
    assert madeup["n_constraints"] == 99 and fails["n_constraints"] == 1200 and fails["iterations"] == 40
    md = (out / "summary.md").read_text()
    row = next(line for line in md.splitlines() if line.startswith("| `madeup`"))
    assert "FAILED: " in row and "residual_force" in row
    assert {"joint_torques.png", "joint_angles.png", "grf.png", "slices_madeup.png"} <= set(doc["figures"])
    assert all((out / f).is_file() for f in doc["figures"])


def test_a_case_expected_to_have_no_solution_passes_when_it_fails_and_fails_the_study_when_it_solves(tmp_path, fake):
    """expected_failure: a negative result (the walk at 2 m/s, config/studies/jog_vs_walk.yaml)."""
    def study(*cases):
        text = "".join(f"  - name: {n}\n" + (f"    expected_failure: {why}\n" if why else "") for n, why in cases)
        return load_study(_study(tmp_path, "name: fake\ndescription: stand-in (Figure 4.12)\nbase_task: BASE\n"
                                           f"cases:\n{text}", "fake.yaml"))

    quiet = RunOptions(jobs=2, command=fake)
    ok = run_study(study(("fails", "too weak")), tmp_path / "a", quiet, echo=lambda s: None)
    assert ok.passed and ok.runs[0].status == "failed" and ok.runs[0].failed_as_expected
    doc = json.loads((tmp_path / "a" / "fake" / "summary.json").read_text())
    assert doc["passed"] and doc["cases"][0]["as_expected"] and doc["cases"][0]["expected_failure"] == "too weak"
    row = next(line for line in (tmp_path / "a" / "fake" / "summary.md").read_text().splitlines()
               if line.startswith("| `fails`"))
    assert "failed (as expected)" in row and "expected: too weak" in row and "Infeasible" in row

    # solved although expected to fail, or invalid (which says nothing about the problem): the study fails
    bad = run_study(study(("madeup", "too weak"), ("invalid", "too weak")), tmp_path / "b", quiet,
                    echo=lambda s: None)
    assert not bad.passed and [bad.case_passed(r) for r in bad.runs] == [False, False]
    md = (tmp_path / "b" / "fake" / "summary.md").read_text()
    assert "expected to fail (too weak) but it ended succeeded" in md
    assert "expected to fail (too weak) but it ended invalid" in md
    # a case without expected_failure that fails still fails the study, beside one that fails as expected
    mixed = run_study(study(("fails", "too weak"), ("invalid", "")), tmp_path / "c", quiet, echo=lambda s: None)
    assert not mixed.passed and [mixed.case_passed(r) for r in mixed.runs] == [True, False]


# ---- the real thing ---------------------------------------------------------------------------------------
def test_jog_study_runs_a_study_end_to_end(solved, tmp_path):
    """The thesis task (in the solution cache: ``solved`` solved it) and a case that cannot validate, 2 jobs."""
    p = _study(tmp_path, """\
        name: e2e
        description: the thesis jog and a jog too fast to validate (Figure 4.1)
        base_task: BASE
        thesis_figures: {joint_torques: "4.2"}
        cases:
          - name: thesis
            label: thesis jog
          - name: too_fast
            overrides: {speed_mps: 9}
    """)
    t0 = time.perf_counter()
    r = subprocess.run([str(BIN / "jog-study"), "run", str(p), "--out", str(tmp_path / "out"), "--jobs", "2"],
                       capture_output=True, text=True, timeout=1800)
    elapsed = time.perf_counter() - t0
    assert r.returncode == 1, r.stderr[-3000:]  # a case failed: non-zero, after writing everything
    out = tmp_path / "out" / "e2e"
    doc = json.loads((out / "summary.json").read_text())
    thesis, too_fast = doc["cases"]
    assert thesis["status"] == "succeeded", thesis["reason"]
    assert Path(thesis["bag"]) == out / "thesis" and (out / "thesis" / "metadata.yaml").is_file()
    assert thesis["audit"]["passed"] is True
    assert thesis["n_constraints"] > 0 and thesis["n_variables"] > 0 and thesis["iterations"] > 0
    assert set(thesis["objective_terms"]) >= {"tracking", "effort"}
    assert thesis["peak_vertical_grf_bw"]["left"] > 1.0  # a jog loads a foot with more than its weight
    assert too_fast["status"] == "invalid" and "speed_mps" in too_fast["reason"] and too_fast["bag"] is None
    md = (out / "summary.md").read_text()
    row = {name: next(line for line in md.splitlines() if line.startswith(f"| `{name}`"))
           for name in ("thesis", "too_fast")}
    assert "| succeeded | passed |" in row["thesis"]
    assert "| invalid |" in row["too_fast"] and "speed_mps" in row["too_fast"]
    for f in ("joint_torques.png", "joint_angles.png", "grf.png", "slices_thesis_jog.png"):
        assert (out / f).is_file() and (out / f).stat().st_size > 10_000, f
    assert "| 4.2 |" in md  # the thesis figure each figure reproduces
    assert "[thesis] [" in r.stderr and "iteration" in r.stderr  # the solve's progress, prefixed by its case
    assert "[too_fast] " in r.stderr
    assert md.strip() in r.stdout  # the table is printed too
    print(f"jog-study e2e: {elapsed:.1f} s; thesis case {thesis['wall_time_s']:.1f} s, "
          f"solve {thesis['solve_time_s']:.1f} s, {thesis['iterations']} iterations")


def test_a_terminated_study_stops_its_running_solves(tmp_path):
    """The cases run in their own sessions (a timed-out one is ended with its process group), so a SIGTERM
    or Ctrl-C to jog-study must end them itself: no solve may go on burning the cores unseen."""
    (tmp_path / "sleeper.py").write_text("import os, sys, time\nprint(f'pid {os.getpid()}', file=sys.stderr, "
                                         "flush=True)\ntime.sleep(300)\n")
    p = _study(tmp_path, "name: term\ndescription: x (Figure 4.1)\nbase_task: BASE\ncases:\n  - name: a\n"
                         "  - name: b\n")
    code = ("import sys; import jog_prediction.studies.runner as r; r.PREDICT_MODULE = 'sleeper'; "
            "from jog_prediction.cli.study import main; "
            f"sys.exit(main(['run', {str(p)!r}, '--out', {str(tmp_path / 'out')!r}, '--jobs', '2']))")
    proc = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(tmp_path)})
    pids = []
    deadline = time.monotonic() + 60
    for line in proc.stderr:
        m = re.search(r"\] pid (\d+)$", line.strip())
        if m:
            pids.append(int(m.group(1)))
        if len(pids) == 2 or time.monotonic() > deadline:
            break
    assert len(pids) == 2, "the two stand-in solves did not start"
    proc.send_signal(signal.SIGTERM)
    rest = proc.stderr.read()
    assert proc.wait(30) == 130, rest
    assert "interrupted" in rest
    for _ in range(50):
        if not any(_alive(pid) for pid in pids):
            break
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in pids), "a solve outlived its study"


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for a parent that does not reap is not)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return not re.search(r"^State:\s+Z", status, re.M)
