"""Scalar figures of motions, for the results JSON and for comparing runs with the thesis's chapter 4.

:func:`motion_metrics` gives one motion's figures as a JSON-safe dict; :func:`comparison_table` lines up the
metrics of several motions (one column per motion) and :func:`format_table` prints that table as aligned
text.

GRFs are in multiples of the subject's weight (``motion.body_weight_n``, loads excluded, as the thesis
normalises; for a bag that does not record it, the URDF's mass less its load bodies); world axes REP-103:
vertical = z, fore-aft = x (+ forward), lateral = y (+ left). Angles follow the model's sign convention (first
motion named is positive: hip flexion +, knee extension +, ankle dorsiflexion +).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import asdict
from functools import lru_cache
from typing import Any, Mapping, Sequence

import numpy as np

from ..motion import Motion

LOADED_FZ_BW = 0.05  # a foot is in stance while it carries more than 5 % BW (the audit's threshold)
FLEXION_DOFS = {
    "hip": "Hip_FlexionExtension",
    "knee": "Knee_ExtensionFlexion",
    "ankle": "Ankle_DorsiPlantarFlexion",
}
# The arms' main torques: a load in the left hand (the thesis's gun) changes these most.
ARM_DOFS = {
    "shoulder": "Shoulder_ExtensionForwardFlexion",
    "elbow": "Elbow_FlexionExtension",
}
SIDES = {"left": "Left", "right": "Right"}
SPINE_LEVELS = ("SpineLow", "SpineMidLow", "SpineMidHigh", "SpineHigh")
LOAD_LINKS = {"backpack": "backpack", "left_hand": "left_hand_load"}  # load name -> URDF link (model/builder.py)
SOLVE_KEYS = ("success", "message", "objective_terms", "constraint_violation", "iterations", "solve_time_s")


def _f(x: Any) -> float | None:
    """A JSON-safe float (NaN/inf become None: JSON has neither)."""
    x = float(x)
    return x if math.isfinite(x) else None


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return _f(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if x is None or isinstance(x, str):
        return x
    return str(x)


# ---- subject and loads ------------------------------------------------------------------------------------
@lru_cache(maxsize=32)
def _urdf_values(urdf: str, element: str, path: str, attribute: str) -> dict[str, float]:
    """{name: the attribute of the child at ``path``} of every <element> of the URDF that has it."""
    out = {}
    for node in ET.fromstring(urdf).iter(element):
        child = node.find(path)
        if child is not None and child.get(attribute) is not None:
            out[node.get("name", "")] = float(child.get(attribute))
    return out


def _urdf_link_masses(urdf: str) -> dict[str, float]:
    return _urdf_values(urdf, "link", "inertial/mass", "value")  # a massless link is absent: 0 to its readers


def loads_kg(motion: Any) -> dict[str, float]:
    """The carried loads' masses (kg) in the motion's model: ``{"backpack": .., "left_hand": ..}``."""
    masses = _urdf_link_masses(motion.urdf)
    return {name: masses.get(link, 0.0) for name, link in LOAD_LINKS.items()}


def subject_weight_n(motion: Any) -> float:
    """The subject's weight (N, loads excluded): the motion's ``body_weight_n``, or for a bag that does not
    record it, g times the URDF's mass less its load bodies."""
    bw = getattr(motion, "body_weight_n", None)
    if bw is not None:
        return float(bw)
    masses = _urdf_link_masses(motion.urdf)
    return (sum(masses.values()) - sum(loads_kg(motion).values())) * _gravity()


def subject_mass_kg(motion: Any) -> float:
    """The subject's mass (kg, loads excluded): weight / g with the g the model was built with."""
    return subject_weight_n(motion) / _gravity()


def strength_use(motion: Any, mass_kg: float, worst: int = 5) -> dict[str, Any]:
    """The torques against a reference subject's strength: for each actuated DOF its peak of tau / tau^U
    (tau > 0) or tau / tau^L (tau < 0), with the static limits of config/torque_limits.yaml for the motion's
    body mass at strength x 1 (the dynamic limits of the solve are lower away from the optimal angle and at
    speed, so this understates what a motion asks of a reference subject). ``strength_scale``: the motion's
    model's effort limits (its URDF) over the reference's, i.e. how strong the subject that was solved is."""
    from ..model.joints import DOF_INDEX
    from ..model.limits import load_torque_limits

    ref = load_torque_limits(mass_kg)
    efforts = _urdf_values(motion.urdf, "joint", "limit", "effort")
    tau = np.asarray(motion.tau, dtype=float)
    ratios, scales = [], []
    for j, name in enumerate(motion.dof_names):
        i = DOF_INDEX.get(name, -1)
        if i < 0 or not ref.actuated[i]:
            continue
        t = tau[:, j]
        r = np.where(t >= 0.0, t / ref.upper[i], t / ref.lower[i])
        ratios.append((float(r.max()), name))
        if name in efforts:
            scales.append(efforts[name] / max(abs(ref.lower[i]), abs(ref.upper[i])))
    ratios.sort(reverse=True)
    return {"peak_over_reference_static": ratios[0][0] if ratios else None,
            "worst_dof": ratios[0][1] if ratios else None,
            "worst_dofs": [{"dof": n, "ratio": r} for r, n in ratios[:worst]],
            "strength_scale": float(np.median(scales)) if scales else None}


# ---- one motion ---------------------------------------------------------------------------------------------
PEAK_PROMINENCE_BW = 0.1  # a vertical-GRF maximum counts as a peak when it stands this far above its valleys


def vertical_force_peaks(fz_bw: np.ndarray, prominence_bw: float = PEAK_PROMINENCE_BW) -> tuple[list[int], float | None]:
    """Peaks of one foot's vertical GRF over a periodic motion, and the lowest force between the first and
    last of them.

    A sample is a peak when it is a local maximum standing at least ``prominence_bw`` above the lower of the
    two valleys that separate it from higher samples on either side (the usual topographic prominence). The
    series is read from the start of the foot's (first) stance, so a stance that wraps around t = 0 / T is
    one interval. Returns (indices into ``fz_bw``, dip) with dip None for fewer than two peaks.
    """
    fz = np.asarray(fz_bw, dtype=float)
    n = fz.size
    unloaded = np.flatnonzero(fz <= LOADED_FZ_BW)
    shift = int(unloaded[0]) if unloaded.size else 0
    seq = np.roll(fz, -shift)
    peaks = []
    for i in range(1, n - 1):
        if not (seq[i] > seq[i - 1] and seq[i] >= seq[i + 1]):
            continue
        left = i
        while left > 0 and seq[left - 1] <= seq[i]:
            left -= 1
        right = i
        while right < n - 1 and seq[right + 1] <= seq[i]:
            right += 1
        base = max(seq[left:i + 1].min(), seq[i:right + 1].min())
        if seq[i] - base >= prominence_bw:
            peaks.append(i)
    dip = float(seq[peaks[0]:peaks[-1] + 1].min()) if len(peaks) > 1 else None
    return [int((i + shift) % n) for i in peaks], dip


def toward_turn_centre(motion: Any, centre_xy: Sequence[float], bw: float) -> dict[str, Any]:
    """Per foot, over its loaded samples (Fz > 5 % BW): the horizontal GRF's component toward the turn centre,
    taken from the foot's centre of pressure (BW; thesis ch. 5: on a curve the lateral GRF points toward the
    centre): its mean, its least value and the fraction of samples where it is > 0. ``total_mean_bw``: both
    feet's components summed and averaged over the whole stride (flight and unloaded samples count 0)."""
    c = np.asarray(centre_xy, dtype=float)
    out: dict[str, Any] = {}
    total = np.zeros(len(motion.time_s))
    for side, w in (("left", motion.grf_left), ("right", motion.grf_right)):
        w = np.asarray(w, dtype=float)
        fz = w[:, 2]
        loaded = fz > LOADED_FZ_BW * bw
        cop = np.stack([-w[:, 4], w[:, 3]], axis=1) / np.where(loaded, fz, 1.0)[:, None]  # moment about the origin
        to_c = c - cop
        to_c /= np.maximum(np.linalg.norm(to_c, axis=1), 1e-9)[:, None]
        along = np.where(loaded, np.sum(w[:, :2] * to_c, axis=1), 0.0)
        total += along
        a = along[loaded] / bw
        out[side] = {"mean_bw": a.mean() if a.size else None, "min_bw": a.min() if a.size else None,
                     "fraction_toward": float(np.mean(a > 0.0)) if a.size else None}
    out["total_mean_bw"] = total.mean() / bw
    return out


def spine_posture(motion: Any) -> dict[str, Any] | None:
    """The trunk's bend over the pelvis: each of flexion and lateral bend summed over the four spine levels, in
    degrees (the thesis's load studies speak of "spine bending"; a curve's lean can come from the spine as well
    as from the whole body). Flexion + forward (the model's ExtensionFlexion is + for extension); lateral bend
    + to the left; on a curve also its mean toward the turn centre (+ toward it). None without the spine DOFs."""
    idx = {n: i for i, n in enumerate(motion.dof_names)}
    names = {m: [f"{lv}_{m}" for lv in SPINE_LEVELS] for m in ("ExtensionFlexion", "LeftRightBend")}
    if any(n not in idx for ns in names.values() for n in ns):
        return None
    q = np.degrees(np.asarray(motion.q, dtype=float))
    flexion = -q[:, [idx[n] for n in names["ExtensionFlexion"]]].sum(axis=1)
    bend = q[:, [idx[n] for n in names["LeftRightBend"]]].sum(axis=1)
    out: dict[str, Any] = {"flexion_mean_deg": flexion.mean(), "flexion_max_deg": flexion.max(),
                           "lateral_bend_mean_deg": bend.mean(), "lateral_bend_peak_abs_deg": np.abs(bend).max()}
    turn = getattr(motion, "stride_turn", None)
    if turn is not None and turn.heading_change_rad != 0.0:  # ccw: the centre on the left
        out["lateral_bend_toward_centre_mean_deg"] = bend.mean() * np.sign(turn.heading_change_rad)
    return out


def motion_metrics(motion: Motion) -> dict[str, Any]:
    """GRF peaks (BW), stance fractions, hip/knee/ankle flexion ranges (deg), their and the arms' (shoulder flexion,
    elbow) peak torques, solve figures.

    ``solve`` always has the keys of ``SOLVE_KEYS`` (null where the motion's summary or the bag's result
    does not say); a Motion fresh from a solve adds its stages and problem size."""
    bw = subject_weight_n(motion)
    mass_kg = bw / _gravity()
    out: dict[str, Any] = {"task_id": motion.task_id, "duration_s": motion.duration_s,
                           "n_samples": int(len(motion.time_s)), "body_weight_n": bw,
                           "subject_mass_kg": mass_kg, "loads_kg": loads_kg(motion)}

    grf: dict[str, Any] = {}
    for side, w in (("left", motion.grf_left), ("right", motion.grf_right)):
        f = np.asarray(w, dtype=float)[:, :3] / bw
        grf[side] = {
            "vertical_peak_bw": f[:, 2].max(),
            "fore_aft_min_bw": f[:, 0].min(),  # braking (negative = backward on the foot)
            "fore_aft_max_bw": f[:, 0].max(),  # propulsion
            "lateral_min_bw": f[:, 1].min(),  # + = world y (left)
            "lateral_max_bw": f[:, 1].max(),
            "lateral_peak_abs_bw": np.abs(f[:, 1]).max(),
            "stance_fraction": float(np.mean(f[:, 2] > LOADED_FZ_BW)),
        }
        peaks, dip = vertical_force_peaks(f[:, 2])
        grf[side]["vertical_peaks"] = len(peaks)  # jogging: one per stance
        grf[side]["vertical_dip_bw"] = dip
    out["grf"] = grf
    turn = getattr(motion, "stride_turn", None)
    if turn is not None:
        out["toward_turn_centre"] = toward_turn_centre(motion, turn.turn_centre_xy_m, bw)

    idx = {n: i for i, n in enumerate(motion.dof_names)}
    rom: dict[str, Any] = {}
    torque: dict[str, Any] = {}
    for side, prefix in SIDES.items():
        for joint, dof in {**FLEXION_DOFS, **ARM_DOFS}.items():
            name = prefix + dof
            if name not in idx:
                continue
            q = np.degrees(np.asarray(motion.q, dtype=float)[:, idx[name]])
            tau = np.asarray(motion.tau, dtype=float)[:, idx[name]]
            key = f"{side}_{joint}"
            if joint in FLEXION_DOFS:
                rom[key] = {"dof": name, "min_deg": q.min(), "max_deg": q.max(), "range_deg": q.max() - q.min()}
            peak = np.abs(tau).max()
            torque[key] = {"dof": name, "min_nm": tau.min(), "max_nm": tau.max(), "peak_abs_nm": peak,
                           "peak_abs_nm_per_kg": peak / mass_kg}
    out["range_of_motion"] = rom
    out["peak_torque"] = torque
    out["strength"] = strength_use(motion, mass_kg)
    spine = spine_posture(motion)
    if spine is not None:
        out["spine"] = spine

    s = getattr(motion, "summary", None)
    if s is not None:
        out["solve"] = {
            "success": s.success,
            "message": s.message,
            "objective_terms": dict(s.objective_terms),
            "constraint_violation": s.constraint_violation,
            "iterations": s.iterations,
            "solve_time_s": s.wall_time_s,
            "wall_time_s": s.wall_time_s,
            "stages": [asdict(st) for st in s.stages],
            "n_variables": s.n_variables,
            "n_constraints": s.n_constraints,
        }
    else:  # a motion read back from a bag carries the JSON result summary instead
        r = getattr(motion, "result", None)
        r = dict(r) if isinstance(r, Mapping) else {}
        solve = {k: r.get(k) for k in SOLVE_KEYS}
        if solve["solve_time_s"] is None:
            solve["solve_time_s"] = r.get("wall_time_s")
        if not isinstance(solve["objective_terms"], Mapping):
            solve["objective_terms"] = None
        out["solve"] = solve
    return _jsonable(out)


# ---- several motions side by side ------------------------------------------------------------------------
# (group, dotted key into motion_metrics, row label, unit, text format, scale applied to the metric)
_JOINT_ROWS = [(side, joint) for joint in FLEXION_DOFS for side in SIDES]
_TORQUE_ROWS = _JOINT_ROWS + [(side, joint) for joint in ARM_DOFS for side in SIDES]
TABLE_ROWS: tuple[tuple[str, str, str, str, str, float], ...] = (
    ("motion", "duration_s", "duration", "s", ".3f", 1.0),
    ("motion", "n_samples", "samples", "", "d", 1.0),
    ("motion", "body_weight_n", "body weight (BW)", "N", ".1f", 1.0),
    ("motion", "loads_kg.backpack", "backpack load", "kg", ".2f", 1.0),
    ("motion", "loads_kg.left_hand", "left-hand load", "kg", ".2f", 1.0),
    *[("ground reaction force", f"grf.{s}.{k}", f"{what}, {s} foot", unit, fmt, scale)
      for s in SIDES
      for k, what, unit, fmt, scale in (
          ("vertical_peak_bw", "peak vertical GRF", "BW", ".3f", 1.0),
          ("vertical_peaks", "vertical GRF peaks (prominence >= 0.1 BW)", "", "d", 1.0),
          ("vertical_dip_bw", "vertical GRF low between first and last peak", "BW", ".3f", 1.0),
          ("fore_aft_min_bw", "peak braking GRF (min fore-aft)", "BW", ".3f", 1.0),
          ("fore_aft_max_bw", "peak propulsive GRF (max fore-aft)", "BW", ".3f", 1.0),
          ("lateral_peak_abs_bw", "peak |lateral GRF|", "BW", ".3f", 1.0),
          ("stance_fraction", "stance (Fz > 5 % BW)", "% of T", ".1f", 100.0))],
    *[("ground reaction force toward the turn centre (curves)", f"toward_turn_centre.{s}.{k}", f"{what}, {s} foot",
       unit, fmt, scale)
      for s in SIDES
      for k, what, unit, fmt, scale in (
          ("mean_bw", "mean over its stance", "BW", ".3f", 1.0),
          ("min_bw", "least over its stance", "BW", ".3f", 1.0),
          ("fraction_toward", "stance samples toward the centre", "%", ".1f", 100.0))],
    ("ground reaction force toward the turn centre (curves)", "toward_turn_centre.total_mean_bw",
     "both feet, mean over the stride", "BW", ".3f", 1.0),
    *[("range of motion", f"range_of_motion.{s}_{j}.range_deg", f"{s} {j} range", "deg", ".1f", 1.0)
      for s, j in _JOINT_ROWS],
    ("spine (four levels summed)", "spine.flexion_mean_deg", "flexion, mean over the stride (+ forward)", "deg",
     ".1f", 1.0),
    ("spine (four levels summed)", "spine.flexion_max_deg", "flexion, most", "deg", ".1f", 1.0),
    ("spine (four levels summed)", "spine.lateral_bend_mean_deg", "lateral bend, mean (+ left)", "deg", ".1f", 1.0),
    ("spine (four levels summed)", "spine.lateral_bend_toward_centre_mean_deg",
     "lateral bend toward the turn centre, mean (curves)", "deg", ".1f", 1.0),
    *[("peak joint torque", f"peak_torque.{s}_{j}.peak_abs_nm", f"{s} {j} peak |torque|", "N*m", ".1f", 1.0)
      for s, j in _TORQUE_ROWS],
    *[("peak joint torque per kg of body mass", f"peak_torque.{s}_{j}.peak_abs_nm_per_kg",
       f"{s} {j} peak |torque|", "N*m/kg", ".3f", 1.0) for s, j in _TORQUE_ROWS],
    ("strength", "strength.strength_scale", "subject's strength (x the reference's, config/torque_limits.yaml)",
     "", ".2f", 1.0),
    ("strength", "strength.peak_over_reference_static", "peak torque / a reference subject's static strength, "
     "worst DOF", "", ".3f", 1.0),
    ("strength", "strength.worst_dof", "that DOF", "", "s", 1.0),
    ("solve", "solve.success", "solver success", "", "b", 1.0),
    ("solve", "solve.iterations", "iterations", "", "d", 1.0),
    ("solve", "solve.solve_time_s", "solve time", "s", ".1f", 1.0),
    ("solve", "solve.constraint_violation", "constraint violation", "", ".2e", 1.0),
)


def _get(d: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(d, Mapping) or part not in d:
            return None
        d = d[part]
    return d


def _scaled(v: Any, scale: float) -> Any:
    if isinstance(v, bool) or v is None or scale == 1.0 or not isinstance(v, (int, float)):
        return v
    return v * scale


def comparison_table(metrics: Sequence[Mapping[str, Any]], labels: Sequence[str],
                     audits: Sequence[bool | None] | None = None) -> dict[str, Any]:
    """The motions' metrics side by side: ``{"columns": labels, "rows": [{"key", "group", "label", "unit",
    "values": [one per column]}]}``, JSON-safe (null where a motion lacks the figure). ``key`` is the dotted
    path into :func:`motion_metrics` (``audit.passed`` for the audit row, from ``audits``); the values are the
    metrics' own, in the row's unit (stance, a fraction in the metrics, is in % of T here). One row per
    objective term that any motion has; ``format`` is how :func:`format_table` prints the values."""
    labels = [str(x) for x in labels]
    if len(labels) != len(metrics):
        raise ValueError(f"{len(metrics)} metrics but {len(labels)} labels")
    rows: list[dict[str, Any]] = []
    if audits is not None:
        if len(audits) != len(metrics):
            raise ValueError(f"{len(metrics)} metrics but {len(audits)} audits")
        rows.append({"key": "audit.passed", "group": "physics audit", "label": "audit passed", "unit": "",
                     "format": "audit", "values": [None if a is None else bool(a) for a in audits]})
    for group, key, label, unit, fmt, scale in TABLE_ROWS:
        rows.append({"key": key, "group": group, "label": label, "unit": unit, "format": fmt,
                     "values": [_scaled(_get(m, key), scale) for m in metrics]})
        if key == "solve.constraint_violation":  # the objective terms after the solver's figures
            terms = dict.fromkeys(t for m in metrics for t in (_get(m, "solve.objective_terms") or {}))
            for t in terms:
                rows.append({"key": f"solve.objective_terms.{t}", "group": "solve", "label": f"objective: {t}",
                             "unit": "", "format": ".5g",
                             "values": [(_get(m, "solve.objective_terms") or {}).get(t) for m in metrics]})
    return _jsonable({"columns": labels, "rows": rows})


def _cell(v: Any, fmt: str) -> str:
    if v is None:
        return "n/a"
    if fmt == "audit":
        return "passed" if v else "FAILED"
    if fmt == "b" or isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    if fmt == "d":
        return f"{int(round(v))}"
    return format(float(v), fmt)


def format_table(table: Mapping[str, Any]) -> str:
    """The comparison table as aligned text: metric and unit columns, then one right-aligned column per
    motion; a heading line before each group of rows; "n/a" where a motion lacks the figure."""
    cols = list(table["columns"])
    head = ["metric", "unit", *cols]
    body: list[list[str] | str] = []
    group = None
    for row in table["rows"]:
        if row["group"] != group:
            group = row["group"]
            body.append(group)
        body.append([row["label"], row["unit"], *(_cell(v, row["format"]) for v in row["values"])])
    cells = [head] + [r for r in body if isinstance(r, list)]
    widths = [max(len(r[i]) for r in cells) for i in range(len(head))]

    def line(r: list[str]) -> str:
        left = f"{r[0]:<{widths[0]}}  {r[1]:<{widths[1]}}"
        return "  ".join([left] + [f"{c:>{w}}" for c, w in zip(r[2:], widths[2:])]).rstrip()

    out = [line(head), "  ".join("-" * w for w in widths)]
    for r in body:
        out.append(f"[{r}]" if isinstance(r, str) else line(r))
    return "\n".join(out)


@lru_cache(maxsize=1)
def _gravity() -> float:
    # the subject's mass is BW / g with the g the model was built with, so N*m/kg matches the thesis's mass
    from .audit import _gravity_mps2

    return _gravity_mps2()
