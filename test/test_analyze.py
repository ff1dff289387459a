"""`jog-analyze` on several bags: overlaid figures (content, units, legends, print quality), the metrics
comparison table as text and JSON, the physics audit flagging a tampered bag (exit 1), unreadable bags (exit 2).

The bags hold SYNTHETIC motions that are physically consistent by construction (standing on both flat feet,
arms swinging; torques by pinocchio.rnea with the ground wrench split between the feet, as in
test_audit.py), so they pass the audit; the tampered bag is one of them with a knee torque changed.
"""
from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import matplotlib as mpl
import numpy as np
import pinocchio as pin
import pytest
from PIL import Image

from jog_prediction.analysis import audit_motion, motion_metrics
from jog_prediction.analysis.audit import _gravity_mps2, zmp_of_wrench
from jog_prediction.analysis.figures import (
    DPI, FIGURE_NAMES, MIN_FONT_PT, MOTION_GID, PER_KG_NAME, WIDTH_IN, figure_set, plot_grf, plot_joints,
    save_figures,
)
from jog_prediction.analysis.metrics import comparison_table, format_table, subject_weight_n
from jog_prediction.bag import write_motion_bag
from jog_prediction.cli import analyze
from jog_prediction.model import Loads, build_human_model
from jog_prediction.model.joints import DOF_INDEX, DOF_NAMES
from jog_prediction.motion import Motion, SolveSummary

T0_NS = 1_000_000_000
BIN = Path(sys.executable).parent
G = _gravity_mps2()  # the model's g: the subject's mass is BW / G
JOINTS = (("Hip_FlexionExtension", "hip"), ("Knee_ExtensionFlexion", "knee"),
          ("Ankle_DorsiPlantarFlexion", "ankle"))


# ---- consistent synthetic motions --------------------------------------------------------------------------
def _root_wrench(m, d, q, qd, qdd):
    pin.rnea(m, d, q, qd, qdd)
    jid = m.getJointId("GR3")
    w = d.oMi[jid].act(d.f[jid])
    return np.concatenate([w.linear, w.angular])


def arm_swing(human, task_id: str, *, n: int, duration: float, amp: float) -> Motion:
    """Standing, arms swinging in opposition over one period (so q(T) = q(0)); tau = rnea with the wrenches."""
    m = human.model
    d = m.createData()
    t = np.linspace(0.0, duration, n)
    w = 2 * np.pi / duration
    q0 = human.standing_configuration()
    q0[DOF_INDEX["RightElbow_FlexionExtension"]] = q0[DOF_INDEX["LeftElbow_FlexionExtension"]] = 0.5
    q = np.tile(q0, (n, 1))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    for name, sign, a in (("RightShoulder_ExtensionForwardFlexion", 1, amp),
                          ("LeftShoulder_ExtensionForwardFlexion", -1, amp),
                          ("RightElbow_FlexionExtension", 1, 0.5 * amp), ("LeftElbow_FlexionExtension", -1, 0.5 * amp)):
        i = DOF_INDEX[name]
        q[:, i] += sign * a * np.sin(w * t)
        qd[:, i] = sign * a * w * np.cos(w * t)
        qdd[:, i] = -sign * a * w * w * np.sin(w * t)
    gl, gr = np.zeros((n, 6)), np.zeros((n, 6))
    for k in range(n):
        W = _root_wrench(m, d, q[k], qd[k], qdd[k])
        pin.framesForwardKinematics(m, d, q[k])
        c = {s: 0.5 * (d.oMf[m.getFrameId(f"{s}_heel")].translation[:2] + d.oMf[m.getFrameId(f"{s}_toe")].translation[:2])
             for s in ("l", "r")}
        z = zmp_of_wrench(W)[:2]
        axis = c["l"] - c["r"]
        al = float(np.clip((z - c["r"]) @ axis / (axis @ axis), 0.2, 0.8))
        shift = z - (al * c["l"] + (1 - al) * c["r"])
        mz = 0.5 * (W[5] - np.cross([*z, 0.0], W[:3])[2])
        for s, alpha, out in (("l", al, gl), ("r", 1 - al, gr)):
            f = alpha * W[:3]
            out[k] = np.concatenate([f, np.cross([*(c[s] + shift), 0.0], f) + [0.0, 0.0, mz]])
    tau = np.zeros_like(q)
    for k in range(n):
        pin.forwardKinematics(m, d, q[k])
        fext = [pin.Force.Zero() for _ in range(m.njoints)]
        for frame, wr in (("l_sole", gl[k]), ("r_sole", gr[k])):
            jid = m.frames[m.getFrameId(frame)].parentJoint
            fext[jid] += d.oMi[jid].actInv(pin.Force(wr[:3], wr[3:]))
        tau[k] = pin.rnea(m, d, q[k], qd[k], qdd[k], fext)
    summary = SolveSummary(task_id, True, "", {"tracking": 1.25, "effort": 0.5}, 1e-9, 17, 4.5)
    return Motion(task_id, DOF_NAMES, t, q, qd, qdd, tau, gl, gr, zmp_of_wrench(gl + gr), human.to_urdf(),
                  human.body_weight_n, summary)


@pytest.fixture(scope="module")
def motions() -> list[Motion]:
    plain = build_human_model()
    loaded = build_human_model(loads=Loads(backpack_kg=18.14))
    return [arm_swing(plain, "no_load", n=61, duration=0.6, amp=0.3),
            arm_swing(loaded, "load_40lb", n=49, duration=0.48, amp=0.4)]


@pytest.fixture(scope="module")
def tampered(motions) -> Motion:
    m = motions[0]
    tau = m.tau.copy()
    tau[20:30, DOF_INDEX["LeftKnee_ExtensionFlexion"]] += 15.0  # torques no longer match motion + wrenches
    return dataclasses.replace(m, task_id="tampered", tau=tau)


@pytest.fixture(scope="module")
def bags(motions, tampered, tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("bags")
    full = {"id": "no_load", "success": True, "message": "", "solve_time_s": 12.5, "iterations": 17,
            "objective_terms": {"tracking": 1.25, "effort": 0.5}, "constraint_violation": 1e-9}
    sparse = {"id": "load_40lb", "success": True, "objective_terms": {"tracking": 2.0}}  # no time, no iterations
    return {"no_load": write_motion_bag(motions[0], out, T0_NS, result_json=full),
            "load_40lb": write_motion_bag(motions[1], out, T0_NS, result_json=sparse),
            "tampered": write_motion_bag(tampered, out, T0_NS)}


def _pct(m):
    return 100.0 * (m.time_s - m.time_s[0]) / (m.time_s[-1] - m.time_s[0])


def _data_lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_gid() == MOTION_GID]


def _legend_texts(fig):
    (leg,) = fig.legends
    return [t.get_text() for t in leg.get_texts()]


def _check_print_layout(fig):
    w, h = fig.get_size_inches()
    assert w <= WIDTH_IN + 1e-9 and h <= 9.0, (w, h)  # prints at 100 % on a report's text width
    texts = [t for t in fig.findobj(mpl.text.Text) if t.get_text().strip() and t.get_visible()]
    small = [(t.get_text(), t.get_fontsize()) for t in texts if t.get_fontsize() < MIN_FONT_PT]
    assert not small, small
    assert fig.get_suptitle()


# ---- the synthetic motions are what the test claims -------------------------------------------------------
def test_the_synthetic_bags_pass_the_audit_and_the_tampered_one_fails(motions, tampered):
    for m in motions:
        rep = audit_motion(m, periodicity="stride")
        assert rep.passed, rep.text()
    assert "torque_consistency" in audit_motion(tampered, periodicity="stride").failed


# ---- figures -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("quantity,unit", [("angle", "deg"), ("torque", "N·m"), ("torque_per_kg", "N·m/kg")])
def test_joint_figures_overlay_every_motion_with_units(motions, quantity, unit):
    labels = ["no load", "40 lb backpack"]
    fig = plot_joints(motions, labels, quantity)
    axes = np.array(fig.axes).reshape(3, 2)
    assert _legend_texts(fig) == labels
    for r, (dof, joint) in enumerate(JOINTS):
        assert unit in axes[r, 0].get_ylabel() and joint in axes[r, 0].get_ylabel()
        for c, side in enumerate(("Left", "Right")):
            ax = axes[r, c]
            assert ax.get_title() == f"{side} {joint}"
            lines = _data_lines(ax)
            assert len(lines) == len(motions)
            for ln, m in zip(lines, motions):
                i = m.dof_names.index(side + dof)
                want = {"angle": np.degrees(m.q[:, i]), "torque": m.tau[:, i],
                        "torque_per_kg": m.tau[:, i] / (m.body_weight_n / G)}[quantity]
                np.testing.assert_allclose(ln.get_ydata(), want, rtol=1e-4, atol=1e-9)
                np.testing.assert_allclose(ln.get_xdata(), _pct(m))
    for ax in axes[-1]:
        assert "%" in ax.get_xlabel() and ax.get_xlim() == (0.0, 100.0)
    # the motions are told apart in colour and in line style (grey print)
    styles = {(ln.get_color(), ln.get_linestyle()) for ln in _data_lines(axes[0, 0])}
    assert len({s[1] for s in styles}) == len(motions) and len({s[0] for s in styles}) == len(motions)
    _check_print_layout(fig)


def test_grf_figure_has_three_components_per_foot_in_body_weights(motions):
    labels = ["no_load", "load_40lb"]
    fig = plot_grf(motions, labels)
    axes = np.array(fig.axes).reshape(3, 2)
    assert _legend_texts(fig) == labels
    for r, (k, what) in enumerate(((2, "vertical"), (0, "fore-aft"), (1, "lateral"))):
        assert "(BW)" in axes[r, 0].get_ylabel() and what in axes[r, 0].get_ylabel()
        for c, side in enumerate(("left", "right")):
            ax = axes[r, c]
            assert what in ax.get_title().lower() and side in ax.get_title()
            lines = _data_lines(ax)
            assert len(lines) == len(motions)
            for ln, m in zip(lines, motions):
                g = m.grf_left if side == "left" else m.grf_right
                np.testing.assert_allclose(ln.get_ydata(), g[:, k] / m.body_weight_n, rtol=1e-9, atol=1e-12)
    # standing on two feet: the vertical GRFs sum to the whole weight in BW (loads included)
    for m in motions:
        total = (m.grf_left[:, 2] + m.grf_right[:, 2]) / m.body_weight_n
        assert total.mean() == pytest.approx(human_total_bw(m), rel=0.01)
    _check_print_layout(fig)


def human_total_bw(m):
    from jog_prediction.analysis.metrics import loads_kg

    return 1.0 + sum(loads_kg(m).values()) * G / m.body_weight_n


def test_flagged_motions_are_named_so_in_every_legend(motions):
    figs = figure_set(motions, ["a", "b"], flagged=[False, True], torque_per_kg=True)
    names = [n for n, _ in figs]
    assert names == [*FIGURE_NAMES, PER_KG_NAME, "slices_a.png", "slices_b.png"]
    for name, make in figs[:4]:
        assert _legend_texts(make()) == ["a", "b (AUDIT FAILED)"], name
    assert "b (AUDIT FAILED)" in figs[-1][1]().get_suptitle()


def test_saved_pngs_are_print_quality(motions, tmp_path):
    paths = save_figures(motions, ["no_load", "load_40lb"], tmp_path, dpi=72)  # below 300 is raised to 300
    assert [p.name for p in paths] == [*FIGURE_NAMES, "slices_no_load.png", "slices_load_40lb.png"]
    for p in paths:
        with Image.open(p) as img:
            assert img.format == "PNG"
            assert img.info["dpi"] == pytest.approx((DPI, DPI), abs=0.5)
            w, h = img.size
            assert w == pytest.approx(WIDTH_IN * DPI, abs=2), (p.name, img.size)
            assert h >= 1200
            px = np.asarray(img.convert("L"), dtype=float)
            assert px.std() > 5.0, f"{p.name} is blank"


# ---- metrics and the comparison table ---------------------------------------------------------------------
def test_metrics_of_recorded_bags_use_null_for_missing_solve_figures(bags):
    from jog_prediction.bag import read_motion

    full = motion_metrics(read_motion(bags["no_load"]))["solve"]
    assert full["iterations"] == 17 and full["solve_time_s"] == 12.5
    assert full["objective_terms"] == {"tracking": 1.25, "effort": 0.5}
    sparse = motion_metrics(read_motion(bags["load_40lb"]))["solve"]
    assert sparse["iterations"] is None and sparse["solve_time_s"] is None and sparse["constraint_violation"] is None
    assert sparse["objective_terms"] == {"tracking": 2.0}


def test_subject_weight_falls_back_to_the_urdf_without_the_loads(motions):
    loaded = motions[1]
    bare = dataclasses.replace(loaded, body_weight_n=None)
    assert subject_weight_n(bare) == pytest.approx(loaded.body_weight_n, rel=1e-9)
    met = motion_metrics(loaded)
    assert met["loads_kg"]["backpack"] == pytest.approx(18.14) and met["loads_kg"]["left_hand"] == 0.0


def test_comparison_table_has_one_column_per_motion_and_direct_values(motions):
    labels = ["no_load", "load_40lb"]
    mets = [motion_metrics(m) for m in motions]
    table = comparison_table(mets, labels, audits=[True, False])
    assert table["columns"] == labels
    rows = {r["key"]: r for r in table["rows"]}
    assert rows["audit.passed"]["values"] == [True, False]
    for side in ("left", "right"):
        want = [float(getattr(m, f"grf_{side}")[:, 2].max() / m.body_weight_n) for m in motions]
        assert rows[f"grf.{side}.vertical_peak_bw"]["values"] == pytest.approx(want, rel=1e-12)
        assert rows[f"grf.{side}.vertical_peak_bw"]["unit"] == "BW"
        assert rows[f"grf.{side}.stance_fraction"]["values"] == [100.0, 100.0]
    assert rows["range_of_motion.left_knee.range_deg"]["values"] == pytest.approx([0.0, 0.0], abs=1e-9)  # standing
    i = DOF_INDEX["RightAnkle_DorsiPlantarFlexion"]
    assert rows["peak_torque.right_ankle.peak_abs_nm"]["values"] == pytest.approx(
        [float(np.abs(m.tau[:, i]).max()) for m in motions], rel=1e-12)
    assert rows["solve.objective_terms.tracking"]["values"] == [1.25, 1.25]
    assert rows["solve.iterations"]["values"] == [17, 17] and rows["solve.solve_time_s"]["values"] == [4.5, 4.5]
    assert json.loads(json.dumps(table, allow_nan=False)) == table

    text = format_table(table)
    lines = text.splitlines()
    assert lines[0].split() == ["metric", "unit", *labels]
    assert len({len(ln) for ln in lines[:2]}) == 1  # the rule under the header spans the columns
    peak = next(ln for ln in lines if ln.startswith("peak vertical GRF, left foot"))
    assert peak.split()[-2:] == [f"{v:.3f}" for v in rows["grf.left.vertical_peak_bw"]["values"]]
    audit = next(ln for ln in lines if ln.startswith("audit passed"))
    assert audit.split()[-2:] == ["passed", "FAILED"]
    # the value columns are right-aligned: every row ends at the same column as the header
    data = [ln for ln in lines[2:] if not ln.startswith("[")]
    assert {len(ln) for ln in data} == {len(lines[0])}


def test_missing_figures_print_as_na_and_json_null(motions):
    mets = [motion_metrics(m) for m in motions]
    mets[1]["solve"] = {"objective_terms": None}  # what a bag whose result says nothing gives
    table = comparison_table(mets, ["a", "b"])
    rows = {r["key"]: r for r in table["rows"]}
    assert rows["solve.iterations"]["values"] == [17, None]
    assert rows["solve.objective_terms.effort"]["values"] == [0.5, None]
    line = next(ln for ln in format_table(table).splitlines() if ln.startswith("iterations"))
    assert line.split()[-2:] == ["17", "n/a"]


def test_bag_labels_are_unique_and_never_a_key_of_the_document():
    P = Path
    assert analyze.bag_labels([P("x/a"), P("y/b")]) == ["a", "b"]
    assert analyze.bag_labels([P("x/a"), P("y/a")]) == ["x/a", "y/a"]
    assert analyze.bag_labels([P("x/a"), P("x/a")]) == ["x/a #1", "x/a #2"]
    assert analyze.bag_labels([P("x/comparison")]) == ["x/comparison"]


# ---- the command --------------------------------------------------------------------------------------------
def _main(capsys, *argv):
    rc = analyze.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_document_of_two_passing_bags(bags, motions, capsys):
    rc, out, err = _main(capsys, bags["no_load"], bags["load_40lb"], "--json")
    assert rc == 0, err
    doc = json.loads(out)  # one document, nothing else on stdout
    assert doc["bags"] == ["no_load", "load_40lb"] and doc["passed"] is True and doc["flagged"] == []
    table = doc["comparison"]
    assert table["columns"] == ["no_load", "load_40lb"]
    rows = {r["key"]: r for r in table["rows"]}
    for lab, m, col in zip(doc["bags"], motions, range(2)):
        e = doc[lab]
        assert e["audit"]["passed"] is True and e["audit"]["failed"] == [] and e["body_weight_source"] == "bag"
        assert Path(e["path"]) == bags[lab]
        want = float(m.grf_right[:, 2].max() / m.body_weight_n)
        assert e["metrics"]["grf"]["right"]["vertical_peak_bw"] == pytest.approx(want, rel=1e-9)
        assert rows["grf.right.vertical_peak_bw"]["values"][col] == e["metrics"]["grf"]["right"]["vertical_peak_bw"]
    # solve figures from each bag's result; null where the result does not have them
    assert rows["solve.solve_time_s"]["values"] == [12.5, None]
    assert rows["solve.iterations"]["values"] == [17, None]
    assert rows["solve.objective_terms.tracking"]["values"] == [1.25, 2.0]
    assert rows["solve.objective_terms.effort"]["values"] == [0.5, None]
    assert rows["loads_kg.backpack"]["values"] == pytest.approx([0.0, 18.14])


def test_text_output_has_the_table_with_one_column_per_bag(bags, motions, capsys):
    rc, out, err = _main(capsys, bags["no_load"], bags["load_40lb"], "--label", "no load", "--label", "40lb")
    assert rc == 0, err
    assert "== no load" in out and "== 40lb" in out and out.count("audit passed (") == 2
    lines = out.splitlines()
    h = next(i for i, ln in enumerate(lines) if ln.startswith("metric "))
    assert lines[h].split()[-3:] == ["no", "load", "40lb"]  # "no load" is one column, two words
    for side in ("left", "right"):
        row = next(ln for ln in lines[h:] if ln.startswith(f"peak vertical GRF, {side} foot"))
        want = [f"{getattr(m, f'grf_{side}')[:, 2].max() / m.body_weight_n:.3f}" for m in motions]
        assert row.split()[-2:] == want
    row = next(ln for ln in lines[h:] if ln.startswith("solve time"))
    assert row.split()[-2:] == ["12.5", "n/a"]
    assert "all 2 bags passed the physics audit" in out


def test_tampered_bag_is_flagged_with_exit_1(bags, capsys, tmp_path):
    rc, out, err = _main(capsys, bags["no_load"], bags["tampered"], "--json", "--plots", tmp_path)
    assert rc == 1
    doc = json.loads(out)
    assert doc["passed"] is False and doc["flagged"] == ["tampered"]
    assert doc["no_load"]["audit"]["passed"] is True
    bad = doc["tampered"]["audit"]
    assert bad["passed"] is False and "torque_consistency" in bad["failed"]
    check = next(c for c in bad["checks"] if c["name"] == "torque_consistency")
    assert check["passed"] is False and check["value"] == pytest.approx(15.0, rel=1e-3) and check["unit"] == "N*m"
    rows = {r["key"]: r for r in doc["comparison"]["rows"]}
    assert rows["audit.passed"]["values"] == [True, False]
    assert "tampered: AUDIT FAILED" in err and "torque_consistency" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [*FIGURE_NAMES, "slices_no_load.png", "slices_tampered.png"])

    rc, out, _ = _main(capsys, bags["no_load"], bags["tampered"])
    assert rc == 1
    head = next(ln for ln in out.splitlines() if ln.startswith("== tampered"))
    assert "AUDIT FAILED" in head and "torque_consistency" in head and "joint torques inconsistent" in head
    audit_row = next(ln for ln in out.splitlines() if ln.startswith("audit passed"))
    assert audit_row.split()[-2:] == ["passed", "FAILED"]
    assert out.rstrip().splitlines()[-1] == "AUDIT FAILED for 1 of 2 bags: tampered"


def test_unreadable_bags_exit_2_with_one_line(bags, tmp_path, capsys):
    empty = tmp_path / "not_a_bag"
    empty.mkdir()
    rc, out, err = _main(capsys, bags["no_load"], empty, "--json")
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "not_a_bag" in err and "metadata.yaml" in err
    cut = tmp_path / "cut"
    cut.mkdir()
    for f in bags["no_load"].iterdir():
        data = f.read_bytes()
        (cut / f.name).write_bytes(data[: len(data) // 2] if f.suffix == ".mcap" else data)
    rc, out, err = _main(capsys, cut)
    assert rc == 2 and out == "" and len(err.strip().splitlines()) == 1 and "truncated" in err
    rc, out, err = _main(capsys, tmp_path / "missing")
    assert rc == 2 and len(err.strip().splitlines()) == 1


def test_label_count_must_match(bags, capsys):
    with pytest.raises(SystemExit) as exc:
        analyze.main([str(bags["no_load"]), "--label", "a", "--label", "b"])
    assert exc.value.code == 2
    assert "--label" in capsys.readouterr().err


def test_console_script_three_bags(bags, tmp_path):
    """The installed command, as a user runs it: straight / loaded / tampered, overlaid figures, exit 1."""
    r = subprocess.run([str(BIN / "jog-analyze"), str(bags["no_load"]), str(bags["load_40lb"]),
                        str(bags["tampered"]), "--json", "--per-kg", "--plots", str(tmp_path / "fig")],
                       capture_output=True, text=True, timeout=600,
                       env={**os.environ, "JOG_PREDICTION_CACHE": str(tmp_path / "cache")})
    assert r.returncode == 1, r.stderr
    doc = json.loads(r.stdout)
    assert doc["bags"] == ["no_load", "load_40lb", "tampered"] and doc["flagged"] == ["tampered"]
    assert [len(r["values"]) for r in doc["comparison"]["rows"]] == [3] * len(doc["comparison"]["rows"])
    names = sorted(p.name for p in (tmp_path / "fig").iterdir())
    assert names == sorted([*FIGURE_NAMES, PER_KG_NAME, "slices_no_load.png", "slices_load_40lb.png",
                            "slices_tampered.png"])


def test_vertical_force_peaks_counts_humps_of_a_stance_that_wraps_around():
    from jog_prediction.analysis.metrics import vertical_force_peaks

    t = np.linspace(0.0, 1.0, 200, endpoint=False)
    stance = t < 0.5
    one = np.where(stance, 2.0 * np.sin(np.pi * t / 0.5), 0.0)
    peaks, dip = vertical_force_peaks(np.roll(one, 130))  # the stance wraps around the end of the series
    assert len(peaks) == 1 and dip is None
    assert np.roll(one, 130)[peaks[0]] == pytest.approx(2.0, abs=1e-3)
    two = np.where(stance, 2.0 * np.sin(np.pi * t / 0.5) - 1.2 * np.sin(np.pi * t / 0.5) ** 8, 0.0)
    peaks, dip = vertical_force_peaks(two)
    assert len(peaks) == 2 and dip == pytest.approx(two[50], abs=1e-9)  # the low at mid-stance, 0.8 BW
    # a ripple smaller than the prominence is not a second peak
    ripple = one + np.where(stance, 0.03 * np.sin(2 * np.pi * t / 0.05), 0.0)
    assert len(vertical_force_peaks(ripple)[0]) == 1
