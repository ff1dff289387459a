"""jog_msgs_py task schema, status events and result summary: defaults = the thesis case, codec round trips,
strict validation naming the field, --set overrides, TASK loading, and a seeded fuzz of malformed messages."""
from __future__ import annotations

import dataclasses
import json
import random
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from jog_msgs_py import (
    EVENT_KINDS,
    MAX_MESSAGE_BYTES,
    Accepted,
    Cancelled,
    EventValidationError,
    Failed,
    JogTask,
    LoadsSpec,
    MarkerSpec,
    PeakGrf,
    Progress,
    Rejected,
    ResultSummary,
    SolverSpec,
    StatusEvent,
    SubjectSpec,
    Succeeded,
    TaskValidationError,
    apply_overrides,
    event_from_json,
    load_task,
    peek_task_id,
    read_task_source,
    schema_table,
    thesis_task_path,
)
from jog_prediction.gait.plan import bruderlin_calvert_step_length_m, make_gait_plan

ROOT = Path(__file__).resolve().parents[1]
TASK_FILE = ROOT / "config" / "tasks" / "straight_stride.yaml"
MSG = "<message>"


def _error(payload) -> TaskValidationError:
    text = payload if isinstance(payload, (str, bytes)) else json.dumps(payload)
    with pytest.raises(TaskValidationError) as info:
        JogTask.from_json(text)
    return info.value


def _task(**fields) -> dict:
    return {"id": "t1", **fields}


def _set_path(d: dict, path: str, value) -> dict:
    d = json.loads(json.dumps(d))
    parts = path.split(".")
    node = d
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    return d


# ---- defaults = the thesis case ------------------------------------------------------------------------------
def test_defaults_are_the_thesis_straight_stride_jog():
    t = JogTask(id="x")
    assert (t.gait, t.formulation, t.path) == ("jog", "stride", "straight")
    assert t.speed_mps == 2.0 and t.step_length_m is None and t.skill_level == 0.0 and t.radius_m == 1.5
    assert t.marker == MarkerSpec(10.0, 0.0)
    assert t.subject == SubjectSpec(1.80, 83.26, "male")
    assert t.loads == LoadsSpec(0.0, 0.0)
    assert t.solver == SolverSpec(max_time_s=1800.0, tolerance=1e-4, control_points=15, nodes=21)
    assert t.subject.mass_kg * 9.81 == pytest.approx(816.78, abs=0.01)  # thesis body weight
    assert t.effective_step_length_m() == pytest.approx(0.6974, abs=1e-9)  # eq. 4.1 at 2 m/s, 1.8 m
    plan = make_gait_plan(**t.gait_plan_kwargs())
    assert plan.step_length_m == pytest.approx(0.6974) and plan.formulation == "stride"


def test_defaults_come_from_the_configuration():
    import yaml

    solver = yaml.safe_load((ROOT / "config" / "solver.yaml").read_text())
    gait = yaml.safe_load((ROOT / "config" / "gait.yaml").read_text())["defaults"]
    t = JogTask(id="x")
    assert t.solver.max_time_s == solver["ipopt"]["max_wall_time_s"]
    assert t.solver.tolerance == solver["ipopt"]["tol"]
    assert (t.solver.control_points, t.solver.nodes) == (solver["formulation"]["control_points"],
                                                          solver["formulation"]["nodes"])
    assert [t.marker.x, t.marker.y] == gait["marker_xy_m"] and t.speed_mps == gait["speed_mps"]


def test_schema_agrees_with_the_model():
    from jog_prediction.model import Loads, Subject
    from jog_prediction.model.anthropometry import segment_table

    t = JogTask(id="x")
    assert Subject(**dataclasses.asdict(t.subject)) == Subject()
    assert Loads(**dataclasses.asdict(t.loads)) == Loads()
    for kg in (0.0, 100.0):
        Loads(backpack_kg=kg, left_hand_kg=kg)
        LoadsSpec(kg, kg)
    for kg in (-1e-6, 100.0 + 1e-6):
        with pytest.raises(ValueError):
            Loads(backpack_kg=kg)
        with pytest.raises(TaskValidationError):
            LoadsSpec(backpack_kg=kg)
    for m in (10.0, 300.0):
        segment_table(1.8, m, "male")
        SubjectSpec(mass_kg=m)
    for m in (10.0 - 1e-6, 300.0 + 1e-6):
        with pytest.raises(ValueError):
            segment_table(1.8, m, "male")
        with pytest.raises(TaskValidationError):
            SubjectSpec(mass_kg=m)
    from jog_prediction.model.limits import STRENGTH_SCALE_RANGE, load_torque_limits

    for k in STRENGTH_SCALE_RANGE:  # the schema's range is the one the limits accept, and no wider
        load_torque_limits(80.0, strength_scale=k)
        SubjectSpec(strength_scale=k)
        for beyond in (k * (1 - 1e-6), k * (1 + 1e-6)):
            if not STRENGTH_SCALE_RANGE[0] <= beyond <= STRENGTH_SCALE_RANGE[1]:
                with pytest.raises(ValueError):
                    load_torque_limits(80.0, strength_scale=beyond)
                with pytest.raises(TaskValidationError):
                    SubjectSpec(strength_scale=beyond)
    for sex in ("male", "female"):
        segment_table(1.8, 80.0, sex)
    lo, hi = (SubjectSpec(stature_m=1.0).stature_m, SubjectSpec(stature_m=2.5).stature_m)
    segment_table(lo, 80.0, "male"), segment_table(hi, 80.0, "male")  # the stature range is one the model builds


@pytest.mark.parametrize("field,value,plan_kw", [
    ("speed_mps", 3.0, "speed_mps"), ("speed_mps", 3.0 + 1e-9, "speed_mps"), ("speed_mps", 0.0, "speed_mps"),
    ("skill_level", 0.001, "skill_level"), ("skill_level", 0.0010001, "skill_level"),
    ("skill_level", -0.0010001, "skill_level"),
    ("stature", 1.0, "stature_m"), ("stature", 0.999, "stature_m"), ("stature", 2.5, "stature_m"),
    ("stature", 2.501, "stature_m"),
    ("step_length_m", 0.18, "step_length_m"), ("step_length_m", 0.1799, "step_length_m"),
    ("step_length_m", 1.17, "step_length_m"), ("step_length_m", 1.1701, "step_length_m"),
    ("speed_mps", 0.1, "speed_mps"),  # eq. 4.1 gives 0.167 m < 0.1 H: both refuse
    ("speed_mps", 0.2, "speed_mps"),  # 0.195 m: both accept
])
def test_schema_accepts_exactly_what_the_gait_plan_accepts(field, value, plan_kw):
    task = _task(subject={"stature_m": value}) if field == "stature" else _task(**{field: value})
    try:
        t = JogTask.from_dict(task)
        schema_ok = True
    except TaskValidationError:
        schema_ok = False
    try:
        make_gait_plan(**{plan_kw: value})
        plan_ok = True
    except ValueError:
        plan_ok = False
    assert schema_ok == plan_ok, (field, value)
    if schema_ok:
        make_gait_plan(**t.gait_plan_kwargs())


# ---- the thesis task file ------------------------------------------------------------------------------------
def test_straight_stride_yaml_is_the_default_task_spelled_out():
    assert thesis_task_path().samefile(TASK_FILE)
    t = load_task(TASK_FILE)
    assert t == JogTask(id="straight_stride")
    raw = read_task_source(str(TASK_FILE))
    assert set(raw) == set(t.to_dict())  # every field spelled out ...
    for group in ("marker", "subject", "loads", "solver"):
        assert set(raw[group]) == set(t.to_dict()[group])
    text = TASK_FILE.read_text()
    for line in text.splitlines():  # ... each with a comment on its source
        if line.strip() and not line.lstrip().startswith("#"):
            assert "#" in line, line


def test_every_leaf_field_is_documented():
    rows = schema_table()
    leaves = {r["field"] for r in rows}
    d = JogTask(id="x").to_dict()
    expect = {f"{k}.{kk}" for k, v in d.items() if isinstance(v, dict) for kk in v} | \
             {k for k, v in d.items() if not isinstance(v, dict)}
    assert leaves == expect
    for r in rows:
        assert r["type"] and r["range"] and r["source"], r


# ---- round trips ---------------------------------------------------------------------------------------------
def test_json_and_string_message_round_trip():
    from std_msgs.msg import String

    t = JogTask(id="rt", gait="walk", path="ccw", speed_mps=1, step_length_m=0.5, skill_level=-0.0005,
                radius_m=3, marker=MarkerSpec(5, -2), subject=SubjectSpec(1.7, 70, "female"),
                loads=LoadsSpec(18.14, 2), solver=SolverSpec(60, 1e-6, 12, 50))
    assert isinstance(t.speed_mps, float) and isinstance(t.marker.x, float)  # ints accepted for floats
    assert JogTask.from_json(t.to_json()) == t
    assert JogTask.from_dict(json.loads(t.to_json())) == t
    msg = t.to_msg()
    assert isinstance(msg, String) and JogTask.from_msg(msg) == t
    assert JogTask.from_json(t.to_json().encode()) == t  # bytes accepted
    assert JogTask.from_json(json.dumps({"id": "rt"})) == JogTask(id="rt")


def test_partial_nested_objects_take_defaults():
    t = JogTask.from_dict(_task(subject={"mass_kg": 70}, solver={"nodes": 40}))
    assert t.subject == SubjectSpec(1.8, 70.0, "male") and t.solver.nodes == 40 and t.solver.control_points == 15


def test_error_text_names_the_field():
    e = _error(_task(subject={"mass_kg": 500}))
    assert str(e) == "subject.mass_kg: must be within 10..300 kg, got 500"
    assert e.field == "subject.mass_kg" and e.task_id == "t1"
    assert isinstance(e, ValueError)
    import pickle

    assert str(pickle.loads(pickle.dumps(e))) == str(e)


# ---- bad input names the field ---------------------------------------------------------------------------------
@pytest.mark.parametrize("payload,field", [
    (_task(colour="red"), "colour"),
    (_task(subject={"height_m": 1.8}), "subject.height_m"),
    (_task(marker={"x": 1, "y": 0, "z": 0}), "marker.z"),
    (_task(loads={"gun_kg": 1.0}), "loads.gun_kg"),
    (_task(solver={"max_iter": 10}), "solver.max_iter"),
    (_task(**{"": 1}), "''"),
    (_task(**{"a.b": 1}), "'a.b'"),
    ({"speed_mps": 2.0}, "id"),
    ({}, "id"),
    (_task(speed_mps="fast"), "speed_mps"),
    (_task(speed_mps=None), "speed_mps"),
    (_task(speed_mps=[2.0]), "speed_mps"),
    (_task(speed_mps=True), "speed_mps"),
    (_task(subject={"mass_kg": False}), "subject.mass_kg"),
    (_task(solver={"nodes": True}), "solver.nodes"),
    (_task(solver={"nodes": 31.0}), "solver.nodes"),
    (_task(solver={"control_points": "9"}), "solver.control_points"),
    (_task(step_length_m="0.7"), "step_length_m"),
    (_task(gait="run"), "gait"),
    (_task(gait=1), "gait"),
    (_task(formulation="STRIDE"), "formulation"),
    (_task(path="circle"), "path"),
    (_task(subject={"sex": "m"}), "subject.sex"),
    (_task(subject=5), "subject"),
    (_task(subject=[1.8, 80]), "subject"),
    (_task(marker=None), "marker"),
    (_task(marker=[10, 0]), "marker"),
    (_task(marker={"x": 0, "y": 0}), "marker"),
    (_task(loads="none"), "loads"),
    (_task(solver={}, loads={"backpack_kg": "18"}), "loads.backpack_kg"),
    (_task(path="cw", step_length_m=1.05, radius_m=0.5), "radius_m"),  # eq. 5.2 needs L < 2R
    (_task(gait="walk", speed_mps=2.6), "speed_mps"),
    (_task(speed_mps=0.1), "step_length_m"),  # eq. 4.1 step length 0.167 m below 0.1 H
    (_task(subject={"stature_m": 1.0}, step_length_m=0.7), "step_length_m"),  # 0.65 H = 0.65 m
])
def test_bad_input_names_the_field(payload, field):
    e = _error(payload)
    assert e.field == field, str(e)
    assert str(e).startswith(field + ": ")


def test_duplicate_keys_are_rejected():
    assert _error('{"id":"a","speed_mps":2,"speed_mps":2.5}').field == "speed_mps"
    assert _error('{"id":"a","subject":{"mass_kg":70,"mass_kg":80}}').field == "subject.mass_kg"


NUMERIC_BAD = {
    "speed_mps": [0, -1, 3.0001, 1e308],
    "step_length_m": [0.1799, 1.1701, 0, -0.5],
    "skill_level": [-0.0011, 0.0011, 1],
    "radius_m": [0.49, 100.01, 0, -1.5],
    "marker.x": [-1000.01, 1000.01],
    "marker.y": [-1000.01, 1000.01],
    "subject.stature_m": [0.99, 2.51, 0],
    "subject.mass_kg": [9.99, 300.01, 500, -83.26],
    "subject.strength_scale": [0.2499, 4.0001, 0, -1],
    "loads.backpack_kg": [-0.01, 100.01],
    "loads.left_hand_kg": [-0.01, 100.01],
    "solver.max_time_s": [0, -1, 86400.01],
    "solver.tolerance": [0, 1e-13, 0.0011, 1, -1e-4],
    "solver.control_points": [5, 21, 0, -9],
    "solver.nodes": [4, 201, 0],
}
NUMERIC_OK = {
    "speed_mps": [1e-3, 3, 3.0], "step_length_m": [0.181, 1.169, None], "skill_level": [-0.001, 0.001, 0],
    "radius_m": [0.5, 100], "marker.x": [-1000, 1000], "marker.y": [-1000, 1000],
    "subject.stature_m": [1.0, 2.5], "subject.mass_kg": [10, 300], "subject.strength_scale": [0.25, 1, 4.0],
    "loads.backpack_kg": [0, 100],
    "loads.left_hand_kg": [0, 100], "solver.max_time_s": [1e-3, 86400], "solver.tolerance": [1e-12, 1e-3],
    "solver.control_points": [6, 20], "solver.nodes": [5, 200],
}


def test_range_tables_cover_every_numeric_field():
    numeric = {r["field"] for r in schema_table() if r["type"].startswith(("number", "integer"))}
    assert numeric == set(NUMERIC_BAD) == set(NUMERIC_OK)


@pytest.mark.parametrize("path", sorted(NUMERIC_BAD))
def test_out_of_range_is_rejected_for_every_numeric_field(path):
    for v in NUMERIC_BAD[path]:
        e = _error(_set_path(_task(), path, v))
        assert e.field == path, (v, str(e))
        assert "got" in e.message
    base = _task(step_length_m=0.7) if path == "speed_mps" else _task()  # eq. 4.1 fails at very low speeds
    for v in NUMERIC_OK[path]:
        t = JogTask.from_dict(_set_path(base, path, v))
        assert JogTask.from_json(t.to_json()) == t


@pytest.mark.parametrize("path", sorted(NUMERIC_BAD))
@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e400", "-1e999"])
def test_nan_and_infinity_are_rejected(path, literal):
    text = json.dumps(_set_path(_task(), path, "@@")).replace('"@@"', literal)
    e = _error(text)
    assert e.field == path, str(e)


@pytest.mark.parametrize("bad_id", [
    "../x", "/etc/passwd", "a/b", "", ".", "..", "x" * 65, "-x", " a", "a b", "a\\b", "x\n", "a\x00", "~",
    "ａｂ", "а", "a\u200b", "a\u202eb", "١٢", "é", "ß", "\ud800", "C:", "$HOME", "a;b", "*", ".hidden",
])
def test_unsafe_ids_are_rejected(bad_id):
    e = _error(_task(id=bad_id))
    assert e.field == "id" and e.task_id is None, str(e)
    assert len(str(e)) < 400


@pytest.mark.parametrize("bad_id", [None, 5, 1.5, True, [], {}])
def test_id_must_be_a_string(bad_id):
    assert _error({"id": bad_id}).field == "id"


@pytest.mark.parametrize("good_id", ["a", "A_1-b", "x" * 64, "0", "_", "straight_stride"])
def test_safe_ids_are_accepted(good_id):
    assert JogTask.from_dict({"id": good_id}).id == good_id


@pytest.mark.parametrize("text", [
    "", " ", "{", "}", "nul", "{'id': 'a'}", '{"id": "a",}', '{"id": "a"} x', "\ufeff{}", "NaN", "[1, 2]",
    "null", "1", '"a task"', "true", "[]", '[{"id": "a"}]', b"\xff\xfe{}", b'{"id": "\xc3"}',
])
def test_unparseable_or_non_object_messages(text):
    e = _error(text)
    assert e.field == MSG and e.task_id is None, str(e)


def test_message_size_limit():
    valid = json.dumps(_task())
    at_limit = valid[:-1] + " " * (MAX_MESSAGE_BYTES - len(valid)) + "}"
    assert len(at_limit.encode()) == MAX_MESSAGE_BYTES
    JogTask.from_json(at_limit)
    assert _error(at_limit[:-1] + " }").field == MSG
    assert _error(_task(gait="j" * 70_000)).field == MSG
    assert _error(json.dumps(_task(colour="é" * 40_000), ensure_ascii=False)).field == MSG  # 80 kB in 40 k chars
    assert _error(b" " * (MAX_MESSAGE_BYTES + 1)).field == MSG
    e = _error(_task(gait="jog" * 2000))  # long but under the limit: rejected by the field, message stays short
    assert e.field == "gait" and len(str(e)) < 300


def test_deep_nesting_and_huge_numbers():
    assert _error("[" * 50_000 + "]" * 50_000).field == MSG
    assert _error('{"id":"a","subject":' + "[" * 5000 + "]" * 5000 + "}").field in ("subject", MSG)
    assert _error('{"id":"a","speed_mps":' + "9" * 4000 + "}").field == "speed_mps"
    assert _error('{"id":"a","solver":{"nodes":' + "9" * 4000 + "}}").field == "solver.nodes"
    assert _error('{"id":"a","speed_mps":' + "9" * 5000 + "}").field == MSG  # beyond Python's int digit limit


def test_direct_construction_is_validated_too():
    with pytest.raises(TaskValidationError, match=r"^subject: "):
        JogTask(id="a", subject={"mass_kg": 70})
    with pytest.raises(TaskValidationError, match=r"^id: "):
        JogTask(id="../a")
    with pytest.raises(TaskValidationError, match=r"^nodes: "):
        SolverSpec(nodes=2)
    with pytest.raises(TaskValidationError, match=r"^speed_mps: "):
        dataclasses.replace(JogTask(id="a"), speed_mps=9.0)


def test_peek_task_id():
    assert peek_task_id({"id": "ok", "speed_mps": "bad"}) == "ok"
    assert peek_task_id({"id": "../x"}) is None and peek_task_id([]) is None and peek_task_id({}) is None
    assert _error(_task(speed_mps="bad")).task_id == "t1"


# ---- --set overrides -----------------------------------------------------------------------------------------
def test_overrides_apply_and_validate():
    base = {"id": "o1"}
    out = apply_overrides(base, ["speed_mps=2.5", "loads.backpack_kg=18.14", "path=cw"])
    assert base == {"id": "o1"}  # not modified
    t = JogTask.from_dict(out)
    assert (t.speed_mps, t.loads.backpack_kg, t.path) == (2.5, 18.14, "cw")
    t = JogTask.from_dict(apply_overrides(JogTask(id="o2", step_length_m=0.6), [
        "solver.tolerance=1e-4", "solver.nodes=40", "step_length_m=null", "subject.sex=female", "id=007",
        "marker.y = -3", "gait=walk", "skill_level=-1.0e-3"]))
    assert t.solver.tolerance == 1e-4 and t.solver.nodes == 40 and t.step_length_m is None
    assert (t.subject.sex, t.id, t.marker.y, t.gait, t.skill_level) == ("female", "007", -3.0, "walk", -0.001)
    t = load_task(TASK_FILE, ["loads.backpack_kg=36.29", "id=loaded_80lb"])
    assert t == JogTask(id="loaded_80lb", loads=LoadsSpec(backpack_kg=36.29))


@pytest.mark.parametrize("override,field", [
    ("speed_mps=9", "speed_mps"),
    ("speed_mps=fast", "speed_mps"),
    ("speed_mps=yes", "speed_mps"),
    ("speed_mps=.nan", "speed_mps"),
    ("speed_mps=.inf", "speed_mps"),
    ("speed_mps=", "speed_mps"),
    ("speed_mps=[1, 2]", "speed_mps"),
    ("loads.backpack_kg=-1", "loads.backpack_kg"),
    ("solver.nodes=31.5", "solver.nodes"),
    ("colour=red", "colour"),
    ("subject.height=2", "subject.height"),
    ("subject.mass_kg.x=2", "subject.mass_kg.x"),
    ("speed_mps.x=2", "speed_mps"),
    ("subject=5", "subject"),
    ("id=../etc", "id"),
    ("gait=yes", "gait"),
    ("noequals", "--set"),
    ("=2", "--set"),
    ("a..b=2", "--set"),
    ("speed_mps=!!python/object:os.system", "speed_mps"),
    ("speed_mps=*alias", "speed_mps"),
])
def test_bad_overrides_name_the_field(override, field):
    with pytest.raises(TaskValidationError) as info:
        apply_overrides({"id": "o1"}, [override])
    assert info.value.field == field, str(info.value)


def test_overrides_need_a_list():
    with pytest.raises(TypeError):
        apply_overrides({"id": "a"}, "speed_mps=2")


# ---- loading a TASK argument -----------------------------------------------------------------------------------
def test_load_task_sources(tmp_path):
    assert load_task('{"id": "inline", "speed_mps": 2.5}') == JogTask(id="inline", speed_mps=2.5)
    (tmp_path / "t.json").write_text(json.dumps({"id": "fromjson", "path": "cw"}))
    assert load_task(tmp_path / "t.json") == JogTask(id="fromjson", path="cw")
    assert load_task(str(tmp_path / "t.json")).id == "fromjson"
    (tmp_path / "t.yaml").write_text("id: fromyaml\nsolver:\n  tolerance: 1e-5\n")
    assert load_task(tmp_path / "t.yaml").solver.tolerance == 1e-5
    for name, text, field in [
        ("dup.yaml", "id: a\nid: b\n", "id"),
        ("nan.yaml", "id: a\nspeed_mps: .nan\n", "speed_mps"),
        ("date.yaml", "id: 2024-01-01\n", "id"),
        ("list.yaml", "- id: a\n", MSG),
        ("empty.yaml", "", MSG),
        ("bad.yaml", "id: [a\n", MSG),
        ("tag.yaml", "id: !!python/name:os.system\n", MSG),
        ("bad.json", "{'id': 'a'}", MSG),
        ("nan.json", '{"id": "a", "radius_m": NaN}', "radius_m"),
        ("big.yaml", "id: a\n" + "#" * MAX_MESSAGE_BYTES, MSG),
        ("bin.yaml", None, MSG),
    ]:
        p = tmp_path / name
        if text is None:
            p.write_bytes(b"id: \xff\xfe\n")
        else:
            p.write_text(text)
        with pytest.raises(TaskValidationError) as info:
            load_task(p)
        assert info.value.field == field, (name, str(info.value))
    for src in ("no/such/file.yaml", "straight_stride", "", "\x00"):
        with pytest.raises(TaskValidationError) as info:
            load_task(src)
        assert info.value.field == MSG
    with pytest.raises(TaskValidationError):
        load_task("[1]")


def test_modules_import_no_ros():
    code = ("import sys, jog_msgs_py, jog_msgs_py.task, jog_msgs_py.events; jog_msgs_py.JogTask(id='a'); "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'std_msgs', 'rosidl_runtime_py', "
            "'builtin_interfaces', 'pinocchio')]; print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


# ---- seeded fuzz ---------------------------------------------------------------------------------------------
NUMERIC_LEAVES = sorted(NUMERIC_BAD)
STRING_LEAVES = ["id", "gait", "formulation", "path", "subject.sex"]
GROUPS = ["marker", "subject", "loads", "solver"]


def _random_valid_task(rng: random.Random, i: int) -> dict:
    def pick(lo, hi):
        r = rng.random()
        return lo if r < 0.05 else hi if r < 0.1 else rng.uniform(lo, hi)

    gait = rng.choice(["jog", "walk"])
    vmax = 3.0 if gait == "jog" else 2.5
    speed = rng.choice([vmax, rng.uniform(1e-3, vmax)])
    H = pick(1.0, 2.5)
    level = pick(-0.001, 0.001)
    bc = bruderlin_calvert_step_length_m(speed, H, level) if gait == "jog" else 0.5
    step = None if 0.1 * H <= bc <= 0.65 * H and rng.random() < 0.5 else pick(0.1 * H, 0.65 * H)
    L = bc if step is None else step
    path = rng.choice(["straight", "cw", "ccw"])
    radius = pick(max(0.5, L / 2 + 1e-6), 100.0) if path != "straight" else pick(0.5, 100.0)
    full = {
        "id": f"fuzz_{i}", "gait": gait, "formulation": rng.choice(["stride", "step"]), "path": path,
        "speed_mps": speed, "step_length_m": step, "skill_level": level, "radius_m": radius,
        "marker": {"x": pick(-1000.0, 1000.0) or 1.0, "y": pick(-1000.0, 1000.0)},
        "subject": {"stature_m": H, "mass_kg": rng.choice([pick(10.0, 300.0), rng.randint(10, 300)]),
                    "sex": rng.choice(["male", "female"])},
        "loads": {"backpack_kg": pick(0.0, 100.0), "left_hand_kg": rng.choice([0, pick(0.0, 100.0)])},
        "solver": {"max_time_s": rng.choice([rng.uniform(1e-3, 86400.0), 86400, 300]),
                   "tolerance": 10 ** rng.uniform(-12, -3), "control_points": rng.randint(6, 20),
                   "nodes": rng.randint(5, 200)},
    }
    # every field but id is optional: drop some (only those the cross-field rules do not depend on)
    out = {"id": full["id"]}
    keep_always = {"gait", "speed_mps", "skill_level", "step_length_m", "path", "radius_m", "subject"}
    for k, v in full.items():
        if k in keep_always or rng.random() < 0.7:
            if isinstance(v, dict) and k != "subject":
                v = {kk: vv for kk, vv in v.items() if rng.random() < 0.7}
            out[k] = v
    return out


def _leaf_parent(task: dict, path: str) -> tuple[dict, str]:
    parts = path.split(".")
    node = task
    for p in parts[:-1]:
        if not isinstance(node.get(p), dict):
            node[p] = {}
        node = node[p]
    return node, parts[-1]


WRONG_TYPES = ["2.0", "", True, False, [], [1.0], {}, {"v": 1}, "null"]


def _mutate(rng: random.Random, task: dict) -> tuple[str | bytes, str | None]:
    """One malformed message from a valid task and the field its error must name (None: any non-empty)."""
    t = json.loads(json.dumps(task))
    kind = rng.randrange(16)
    if kind == 0:  # delete the required id
        del t["id"]
        return json.dumps(t), "id"
    if kind == 1:  # unknown field, any level
        where = rng.choice(["", *GROUPS])
        name = rng.choice(["extra", "Speed_mps", "speed", "id ", "ID", "__proto__", "x" * 30, "1", "mass"])
        if where:
            node, _ = _leaf_parent(t, where + ".dummy")
            node[name] = rng.choice([1, "a", None, [], {}])
            return json.dumps(t), f"{where}.{name}"
        t[name] = rng.choice([1, "a", None, [], {}])
        return json.dumps(t), name if name.isprintable() else None
    if kind == 2:  # retype a numeric leaf
        path = rng.choice(NUMERIC_LEAVES)
        node, leaf = _leaf_parent(t, path)
        choices = [v for v in WRONG_TYPES if not (v is None and leaf == "step_length_m")]
        node[leaf] = rng.choice(choices)
        return json.dumps(t), path
    if kind == 3:  # retype a string leaf
        path = rng.choice(STRING_LEAVES)
        node, leaf = _leaf_parent(t, path)
        node[leaf] = rng.choice([1, 2.5, True, None, [], {}, ["jog"], {"jog": 1}])
        return json.dumps(t), path
    if kind == 4:  # retype a group
        g = rng.choice(GROUPS)
        t[g] = rng.choice([1, "x", None, True, [], [1, 2], 0.5])
        return json.dumps(t), g
    if kind == 5:  # huge / out-of-range numbers, as raw JSON text
        path = rng.choice(NUMERIC_LEAVES)
        node, leaf = _leaf_parent(t, path)
        node[leaf] = "@@"
        lit = rng.choice(["1e308", "-1e308", "1" + "0" * rng.randint(20, 4000), "-" + "9" * rng.randint(30, 300),
                          "1e400", "NaN", "Infinity", "-Infinity", "1e-400" if leaf in ("max_time_s", "tolerance",
                                                                                        "stature_m") else "1e308"])
        return json.dumps(t).replace('"@@"', lit), path
    if kind == 6:  # huge strings
        path = rng.choice(STRING_LEAVES)
        node, leaf = _leaf_parent(t, path)
        n = rng.choice([65, 1000, 70_000])
        node[leaf] = rng.choice(["x", "jog", "é", "\ud800", "/"]) * n
        return json.dumps(t), MSG if n == 70_000 else path
    if kind == 7:  # garbage bytes
        data = bytes(rng.randrange(256) for _ in range(rng.randint(0, 200)))
        return data, MSG
    if kind == 8:  # garbage spliced into valid JSON
        text = json.dumps(t)
        pos = rng.randrange(1, len(text))
        junk = "".join(rng.choice('{}[]":,\\\x00\x7fé\ud7ff') for _ in range(rng.randint(1, 5)))  # no blank
        return text[:pos] + junk + text[pos:], None
    if kind == 9:  # truncated
        text = json.dumps(t)
        return text[:rng.randrange(len(text))], MSG
    if kind == 10:  # deep nesting, as a field value or as the message
        depth = rng.choice([10, 500, 3000, 20_000])
        if rng.random() < 0.5:
            return "[" * depth + "]" * depth, MSG
        path = rng.choice(NUMERIC_LEAVES + STRING_LEAVES + GROUPS)
        if path in GROUPS:
            t[path] = "@@"
        else:
            node, leaf = _leaf_parent(t, path)
            node[leaf] = "@@"
        opener = rng.choice(["[", '{"a":'])
        closer = "]" if opener == "[" else "}"
        return json.dumps(t).replace('"@@"', opener * depth + "1" + closer * depth), None
    if kind == 11:  # an unsafe id
        t["id"] = rng.choice(["../x", "/etc/passwd", "a/b", "", ".", "x" * 65, "ａ", "a\u202e", "x\n", "-a",
                              "\u0000", "..", "a b", "é"])
        return json.dumps(t), "id"
    if kind == 12:  # not an object
        return json.dumps(rng.choice([[t], 1, "task", None, True, [], 2.5])), MSG
    if kind == 13:  # duplicate key
        text = json.dumps(t)
        return text[:-1] + ', "id": "dup"}', "id"
    if kind == 14:  # invalid UTF-8 inside the bytes of a valid task
        raw = json.dumps(t).encode()
        pos = rng.randrange(len(raw))
        return raw[:pos] + rng.choice([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x80"]) + raw[pos:], MSG
    # kind 15: several mutations in a row
    text, _ = _mutate(rng, t)
    if isinstance(text, bytes):
        return text, MSG
    try:
        inner = json.loads(text)
    except (ValueError, RecursionError):
        return text, MSG
    if isinstance(inner, dict):
        inner.pop("id", None) if rng.random() < 0.3 else inner.update({"zz_extra": 1})
        return json.dumps(inner), None
    return text, MSG


def test_fuzz_malformed_messages_raise_task_validation_error_only():
    rng = random.Random(20240611)
    n, counts = 1200, {}
    t0 = time.perf_counter()
    for i in range(n):
        base = _random_valid_task(rng, i)
        payload, field = _mutate(rng, base)
        try:
            JogTask.from_json(payload)
        except TaskValidationError as e:
            assert e.field, payload[:200]
            assert str(e).startswith(e.field + ": ")
            assert len(str(e)) < 1000
            if field is not None:
                assert e.field == field, (str(e)[:300], repr(payload)[:300])
            counts[e.field.split(".")[0]] = counts.get(e.field.split(".")[0], 0) + 1
        except Exception as e:  # pragma: no cover - the failure being tested for
            pytest.fail(f"{type(e).__name__}: {e} for {repr(payload)[:300]}")
        else:
            pytest.fail(f"accepted a malformed task: {repr(payload)[:300]}")
    assert counts.get(MSG, 0) > 100 and len(counts) >= 10  # the mutations reach many fields and the parser
    assert time.perf_counter() - t0 < 3.0


def test_fuzz_valid_tasks_pass_and_round_trip():
    rng = random.Random(7)
    planned = 0
    for i in range(600):
        d = _random_valid_task(rng, i)
        t = JogTask.from_json(json.dumps(d))
        assert JogTask.from_json(t.to_json()) == t
        assert JogTask.from_dict(apply_overrides(d, [])) == t
        if t.path == "straight" and planned < 60:  # what the schema accepts, the gait plan accepts
            plan = make_gait_plan(**t.gait_plan_kwargs())
            assert plan.step_length_m == pytest.approx(t.effective_step_length_m())
            planned += 1
    assert planned == 60


def test_fuzz_overrides():
    rng = random.Random(3)
    for i in range(300):
        d = _random_valid_task(rng, i)
        path = rng.choice(NUMERIC_LEAVES + STRING_LEAVES)
        value = rng.choice(["1", "2.5", "-1", "1e-4", "yes", "null", "", "x" * 100, "[1]", "{a: 1}", "1e999",
                            ".nan", "0x10", "jog", "cw", "female", "!!binary aGk=", "&a 1", "'2'", "%"])
        try:
            out = apply_overrides(d, [f"{path}={value}"])
        except TaskValidationError as e:  # the field itself, or a cross-field rule it broke
            assert e.field and e.field != MSG and str(e).startswith(e.field + ": "), str(e)
        except Exception as e:  # pragma: no cover
            pytest.fail(f"{type(e).__name__}: {e} for {path}={value}")
        else:
            JogTask.from_dict(out)


# ---- status events and the result ------------------------------------------------------------------------------
def _events():
    return [
        Accepted(id="e1", queue_position=2),
        Progress(id="e1", iteration=12, objective=3.5, infeasibility=1e-3, stage="tracking+effort"),
        Succeeded(id="e1", bag_path="bags/e1", solve_time_s=42.0),
        Failed(id="e1", reason="Maximum_WallTime_Exceeded"),
        Cancelled(id="e1"),
        Rejected(id=None, reason="<message>: invalid JSON"),
        Rejected(id="e2", reason="queue full"),
    ]


def test_event_kinds_and_round_trips():
    from std_msgs.msg import String

    assert set(EVENT_KINDS) == {"accepted", "progress", "succeeded", "failed", "cancelled", "rejected"}
    now = time.time_ns()
    for ev in _events():
        assert abs(ev.stamp_ns - now) < 60e9  # wall clock
        d = json.loads(ev.to_json())
        assert d["event"] == ev.kind and d["id"] == ev.id and d["stamp_ns"] == ev.stamp_ns
        assert event_from_json(ev.to_json()) == ev
        assert type(ev).from_json(ev.to_json()) == ev
        msg = ev.to_msg()
        assert isinstance(msg, String) and StatusEvent.from_msg(msg) == ev
    with pytest.raises(TypeError):
        StatusEvent(id="a")


def test_progress_tolerates_solver_non_finite_values():
    ev = Progress(id="p", iteration=0, objective=float("inf"), infeasibility=float("nan"))
    assert ev.objective is None and ev.infeasibility is None
    assert event_from_json(ev.to_json()) == ev


def test_rejected_for_error_and_truncated_reasons():
    err = _error(_task(speed_mps="x"))
    rej = Rejected.for_error(err)
    assert rej.id == "t1" and rej.reason.startswith("speed_mps: ")
    assert Rejected.for_error(_error("[")).id is None
    assert len(Failed(id="a", reason="x" * 100_000).reason) <= 4000
    assert len(Failed(id="a", reason="x" * 100_000).to_json()) < MAX_MESSAGE_BYTES


@pytest.mark.parametrize("payload,field", [
    ({"event": "finished", "id": "a", "stamp_ns": 1}, "event"),
    ({"id": "a", "stamp_ns": 1}, "event"),
    ({"event": "accepted", "stamp_ns": 1}, "id"),
    ({"event": "accepted", "id": "a"}, "stamp_ns"),
    ({"event": "accepted", "id": "a", "stamp_ns": 1, "extra": 1}, "extra"),
    ({"event": "accepted", "id": "../a", "stamp_ns": 1}, "id"),
    ({"event": "accepted", "id": "a", "stamp_ns": -1}, "stamp_ns"),
    ({"event": "accepted", "id": "a", "stamp_ns": 1.5}, "stamp_ns"),
    ({"event": "accepted", "id": "a", "stamp_ns": True}, "stamp_ns"),
    ({"event": "progress", "id": "a", "stamp_ns": 1, "objective": 1, "infeasibility": 0}, "iteration"),
    ({"event": "progress", "id": "a", "stamp_ns": 1, "iteration": -1, "objective": 1, "infeasibility": 0},
     "iteration"),
    ({"event": "progress", "id": "a", "stamp_ns": 1, "iteration": 1, "objective": "1", "infeasibility": 0},
     "objective"),
    ({"event": "failed", "id": "a", "stamp_ns": 1}, "reason"),
    ({"event": "failed", "id": "a", "stamp_ns": 1, "reason": 5}, "reason"),
    ({"event": "succeeded", "id": "a", "stamp_ns": 1, "solve_time_s": -1}, "solve_time_s"),
    ([], MSG),
])
def test_bad_events_name_the_field(payload, field):
    with pytest.raises(EventValidationError) as info:
        event_from_json(json.dumps(payload))
    assert info.value.field == field, str(info.value)


def test_event_decoding_is_strict():
    for text in ["", "{", "[1]", '{"event":"accepted","id":"a","stamp_ns":NaN}', b"\xff",
                 " " * (MAX_MESSAGE_BYTES + 1)]:
        with pytest.raises(EventValidationError):
            event_from_json(text)
    with pytest.raises(EventValidationError, match="^event: must be 'accepted'"):
        Accepted.from_json(Cancelled(id="a").to_json())
    e = '{"event":"progress","id":"a","stamp_ns":1,"iteration":1,"objective":NaN,"infeasibility":0}'
    with pytest.raises(EventValidationError, match="^objective: "):
        event_from_json(e)


def test_result_summary_round_trip_and_from_the_core():
    from jog_prediction.motion import SolveSummary

    s = SolveSummary(task_id="r1", success=True, message="", objective_terms={"tracking": 0.1, "effort": 2.0},
                     constraint_violation=1e-6, iterations=321, wall_time_s=55.5, n_variables=825,
                     n_constraints=4321)
    r = ResultSummary.from_solve_summary(s, bag_path="bags/r1", peak_grf_bw=PeakGrf(2.4, 2.5),
                                         start_stamp_ns=1_700_000_000_000_000_000)
    d = json.loads(r.to_json())
    assert set(d) == {"id", "success", "message", "bag_path", "solve_time_s", "objective_terms", "peak_grf_bw",
                      "iterations", "constraint_violation", "start_stamp_ns", "n_variables", "n_constraints"}
    assert d["peak_grf_bw"] == {"left": 2.4, "right": 2.5} and d["iterations"] == 321
    assert (d["n_variables"], d["n_constraints"]) == (825, 4321)  # the problem's size, as the thesis reports it
    assert ResultSummary.from_json(r.to_json()) == r and ResultSummary.from_msg(r.to_msg()) == r
    grf = np.zeros((5, 6))
    grf[2, 2] = 1633.56
    motion = SimpleNamespace(summary=s, body_weight_n=816.78, grf_left=grf, grf_right=grf * 0.5)
    m = ResultSummary.from_motion(motion, start_stamp_ns=5)
    assert m.peak_grf_bw.left == pytest.approx(2.0) and m.peak_grf_bw.right == pytest.approx(1.0)
    failed = ResultSummary(id="r2", success=False, message="infeasible",
                           objective_terms={"tracking": float("nan")})
    assert ResultSummary.from_json(failed.to_json()) == failed and failed.objective_terms["tracking"] is None
    # the bag writer's minimal result (jog_prediction/bag/writer.py _default_result) decodes
    minimal = {"id": "r3", "success": True, "message": "", "start_stamp_ns": 7, "solve_time_s": 1.0,
               "objective_terms": {"tracking": 1.0}}
    assert ResultSummary.from_dict(minimal).start_stamp_ns == 7


@pytest.mark.parametrize("payload,field", [
    ({"success": True}, "id"),
    ({"id": "a"}, "success"),
    ({"id": "a", "success": 1}, "success"),
    ({"id": "a", "success": True, "grf": 1}, "grf"),
    ({"id": "a", "success": True, "peak_grf_bw": {"left": 1, "centre": 2}}, "peak_grf_bw.centre"),
    ({"id": "a", "success": True, "peak_grf_bw": 2.0}, "peak_grf_bw"),
    ({"id": "a", "success": True, "peak_grf_bw": {"left": "2"}}, "peak_grf_bw.left"),
    ({"id": "a", "success": True, "objective_terms": {"t": "1"}}, "objective_terms.t"),
    ({"id": "a", "success": True, "objective_terms": [1]}, "objective_terms"),
    ({"id": "a", "success": True, "iterations": 1.5}, "iterations"),
    ({"id": "a", "success": True, "n_constraints": -1}, "n_constraints"),
    ({"id": "a", "success": True, "start_stamp_ns": -5}, "start_stamp_ns"),
    ({"id": "a", "success": True, "bag_path": 5}, "bag_path"),
])
def test_bad_results_name_the_field(payload, field):
    with pytest.raises(EventValidationError) as info:
        ResultSummary.from_json(json.dumps(payload))
    assert info.value.field == field, str(info.value)


def test_fuzz_events_raise_event_validation_error_only():
    rng = random.Random(11)
    samples = [ev.to_dict() for ev in _events()]
    samples.append(ResultSummary(id="r", success=True, objective_terms={"a": 1.0}).to_dict())
    for i in range(300):
        d = json.loads(json.dumps(rng.choice(samples)))
        is_result = "event" not in d
        k = rng.randrange(5)
        if k == 0:
            d[rng.choice(list(d))] = rng.choice([None, True, "x" * 70, [], {}, -1, 1e308, "\ud800"])
        elif k == 1:
            d[rng.choice(["extra", "Event", "kind", ""])] = 1
        elif k == 2:
            del d[rng.choice([key for key in d if key in ("id", "event", "success", "stamp_ns", "reason",
                                                                  "iteration")] or list(d))]
        text = json.dumps(d)
        if k == 3:
            text = text[:rng.randrange(len(text))]
        elif k == 4:
            text = "".join(rng.choice("{}[]\":,NaInfity0123 ") for _ in range(rng.randint(0, 40)))
        try:
            (ResultSummary.from_json if is_result else event_from_json)(text)
        except EventValidationError as e:
            assert e.field
        except Exception as e:  # pragma: no cover
            pytest.fail(f"{type(e).__name__}: {e} for {text[:200]!r}")
