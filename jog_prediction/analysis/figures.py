"""Thesis-style figures (ch. 4) of one or several motions overlaid, at print quality.

- ``joint_angles.png`` / ``joint_torques.png`` (optionally ``joint_torques_per_kg.png``): sagittal-plane
  angle (deg) and torque (N*m, or N*m per kg of the subject's mass) of the hip, knee and ankle, left and
  right, against % of the motion;
- ``grf.png``: the three ground-reaction-force components (vertical, fore-aft, lateral) of each foot in body
  weights against % of the motion;
- ``slices_<label>.png``: stick figures of each motion at 0, 25, 50, 75, 100 % T.

Every line figure overlays all the motions given, one colour and line style per motion (distinct in grey
print too) and one figure legend naming each. Figures are sized for a report's text width (7 in) with fonts
of 7-10.5 pt at that size and saved at 300 dpi, so they print at 100 % without rescaling.

Only matplotlib's object API with the Agg canvas is used (no pyplot): nothing here touches a global backend
or needs a display, so it runs in ROS nodes, CI and threads alike. World axes are REP-103 (x forward, y left,
z up); the thesis's axes differ (docs/model.md), its vertical/fore-aft/lateral names are used for the GRF.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Callable, Sequence

import matplotlib as mpl
import numpy as np
import pinocchio as pin
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..motion import Motion
from .audit import DEFAULT_CONTACT_FRAMES, ROOT_DOFS, dof_permutation, load_urdf_model
from .metrics import subject_mass_kg, subject_weight_n

DPI = 300  # print quality; save_figures never writes less
WIDTH_IN = 7.0  # a report's text width: the figures print at 100 % there
MIN_FONT_PT = 7.0  # the smallest text in any figure, at WIDTH_IN
SLICE_FRACTIONS = (0.0, 0.25, 0.5, 0.75, 1.0)
STYLE = {
    "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 8.5, "legend.fontsize": 8.5,
    "legend.title_fontsize": 8.5, "figure.titlesize": 10.5, "xtick.labelsize": 8, "ytick.labelsize": 8,
    "axes.grid": True, "grid.alpha": 0.3, "lines.linewidth": 1.4, "axes.linewidth": 0.8,
    "savefig.dpi": DPI, "figure.dpi": 100,
}
SIDES = ("left", "right")
SIDE_PREFIX = {"left": "Left", "right": "Right"}
# (DOF suffix, joint, positive motion, negative motion): "the first motion named is positive" (model/joints.py)
SAGITTAL_JOINTS = (
    ("Hip_FlexionExtension", "hip", "flexion", "extension"),
    ("Knee_ExtensionFlexion", "knee", "extension", "flexion"),
    ("Ankle_DorsiPlantarFlexion", "ankle", "dorsiflexion", "plantarflexion"),
)
# (world axis, component, y label)
GRF_AXES = (
    (2, "vertical", "vertical GRF (BW)\n+ up"),
    (0, "fore-aft", "fore-aft GRF (BW)\n+ forward (propulsion)"),
    (1, "lateral", "lateral GRF (BW)\n+ left (world y)"),
)
QUANTITY_UNITS = {"angle": "deg", "torque": "N·m", "torque_per_kg": "N·m/kg"}
X_LABEL = "motion (% of duration T)"
LINE_STYLES = ("-", "--", "-.", ":")
LOAD_FRAMES = ("backpack", "left_hand_load")
SIDE_COLOURS = {"left": "tab:blue", "right": "tab:red", "mid": "0.25"}
MOTION_GID = "motion"  # the gid of every data line (the zero lines have none): what tests count


def _percent(m: Motion) -> np.ndarray:
    t = np.asarray(m.time_s, dtype=float)
    return 100.0 * (t - t[0]) / max(t[-1] - t[0], 1e-12)


def _new_figure(w: float, h: float) -> Figure:
    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def motion_styles(n: int) -> list[dict]:
    """Colour and line style of each of ``n`` overlaid motions: tab10 colours, line styles cycling too."""
    cycle = mpl.colormaps["tab10"]
    return [{"color": cycle(i % 10), "linestyle": LINE_STYLES[i % len(LINE_STYLES)]} for i in range(n)]


def _finish_percent_axes(axes) -> None:
    for ax in np.ravel(axes):
        ax.set_xlim(0.0, 100.0)
        ax.xaxis.set_major_locator(mpl.ticker.MultipleLocator(25))
        ax.yaxis.set_major_locator(MaxNLocator(5))
        ax.axhline(0.0, color="0.5", lw=0.7, zorder=0)
    for ax in np.atleast_2d(axes)[-1]:
        ax.set_xlabel(X_LABEL)


def _motion_legend(fig: Figure, styles: Sequence[dict], labels: Sequence[str]) -> None:
    """One legend for the whole figure, below the panels, naming each motion."""
    handles = [mpl.lines.Line2D([], [], **st) for st in styles]
    fig.legend(handles, list(labels), loc="outside lower center", ncol=min(len(labels), 3), title="bag",
               frameon=False)


def _check_labels(motions, labels) -> tuple[list, list[str]]:
    motions = list(motions)
    labels = [str(x) for x in labels]
    if len(labels) != len(motions):
        raise ValueError(f"{len(motions)} motions but {len(labels)} labels")
    if not motions:
        raise ValueError("no motion to plot")
    return motions, labels


def plot_joints(motions: Sequence[Motion], labels: Sequence[str], quantity: str) -> Figure:
    """Sagittal-plane hip, knee and ankle ``quantity`` of every motion: "angle" (deg), "torque" (N*m) or
    "torque_per_kg" (N*m per kg of the subject's mass, loads excluded). 3 x 2 panels: hip / knee / ankle
    rows, left / right columns, each row on one y scale; x is % of each motion's own duration."""
    if quantity not in QUANTITY_UNITS:
        raise ValueError(f"quantity must be one of {sorted(QUANTITY_UNITS)}, got {quantity!r}")
    motions, labels = _check_labels(motions, labels)
    unit = QUANTITY_UNITS[quantity]
    what = "angle" if quantity == "angle" else "torque"
    with mpl.rc_context(STYLE):
        fig = _new_figure(WIDTH_IN, 7.8)
        axes = fig.subplots(len(SAGITTAL_JOINTS), 2, sharex=True, sharey="row")
        styles = motion_styles(len(motions))
        for r, (dof, joint, pos, neg) in enumerate(SAGITTAL_JOINTS):
            for c, side in enumerate(SIDES):
                ax = axes[r, c]
                name = SIDE_PREFIX[side] + dof
                for m, st in zip(motions, styles):
                    if name not in m.dof_names:
                        continue
                    i = list(m.dof_names).index(name)
                    y = np.asarray(m.q if quantity == "angle" else m.tau, dtype=float)[:, i]
                    if quantity == "angle":
                        y = np.degrees(y)
                    elif quantity == "torque_per_kg":
                        y = y / subject_mass_kg(m)
                    ax.plot(_percent(m), y, gid=MOTION_GID, **st)
                ax.set_title(f"{side.capitalize()} {joint}")
                if c == 0:
                    ax.set_ylabel(f"{joint} {what} ({unit})\n+ {pos} / − {neg}")
        _finish_percent_axes(axes)
        _motion_legend(fig, styles, labels)
        if quantity == "angle":
            fig.suptitle("Joint angles, sagittal plane")
        elif quantity == "torque":
            fig.suptitle("Joint torques, sagittal plane")
        else:
            fig.suptitle("Joint torques per kg of body mass (loads excluded), sagittal plane")
    return fig


def plot_grf(motions: Sequence[Motion], labels: Sequence[str]) -> Figure:
    """3 x 2 panels: vertical / fore-aft / lateral rows, left / right foot columns, in body weights (each
    motion's subject weight, loads excluded) against % of each motion's own duration."""
    motions, labels = _check_labels(motions, labels)
    with mpl.rc_context(STYLE):
        fig = _new_figure(WIDTH_IN, 7.8)
        axes = fig.subplots(len(GRF_AXES), 2, sharex=True, sharey="row")
        styles = motion_styles(len(motions))
        for r, (k, what, ylabel) in enumerate(GRF_AXES):
            for c, side in enumerate(SIDES):
                ax = axes[r, c]
                for m, st in zip(motions, styles):
                    w = np.asarray(m.grf_left if side == "left" else m.grf_right, dtype=float)
                    ax.plot(_percent(m), w[:, k] / subject_weight_n(m), gid=MOTION_GID, **st)
                ax.set_title(f"{what.capitalize()} GRF, {side} foot")
                if c == 0:
                    ax.set_ylabel(ylabel)
        _finish_percent_axes(axes)
        _motion_legend(fig, styles, labels)
        bw = ", ".join(dict.fromkeys(f"{subject_weight_n(m):.0f} N" for m in motions))
        fig.suptitle(f"Ground reaction forces per foot in body weights (BW = {bw})")
    return fig


# ---- stick figures -----------------------------------------------------------------------------------------
class StickModel:
    """Joint centres of the motion's URDF model by pinocchio FK, as parent -> child segments per side."""

    def __init__(self, motion: Motion):
        self.model = load_urdf_model(motion.urdf)
        self.data = self.model.createData()
        self.perm = dof_permutation(self.model, motion.dof_names)
        m = self.model
        children: dict[int, list[int]] = {j: [] for j in range(m.njoints)}
        for j in range(1, m.njoints):
            children[m.parents[j]].append(j)
        hidden = {m.getJointId(n) for n in ROOT_DOFS if n != "GR3"} | {0}  # the root chain has no segment
        self.segments = [(m.parents[j], j, self._side(m.names[j])) for j in range(1, m.njoints)
                         if m.names[j] not in ROOT_DOFS and m.parents[j] not in hidden]
        self.feet = {}
        foot_joints = set()
        for side, frames in DEFAULT_CONTACT_FRAMES.items():
            ids = [m.getFrameId(f) for f in frames if m.existFrame(f)]
            if len(ids) == 3:
                ankle = m.frames[ids[0]].parentJoint
                self.feet[side] = (ankle, ids, m.frames[ids[2]].parentJoint)
                foot_joints |= {ankle, m.frames[ids[2]].parentJoint}
        # a leaf body without contact points (head, hands) is drawn to twice its CoM: roughly its far end
        self.tips = [(j, 2.0 * np.array(m.inertias[j].lever), self._side(m.names[j])) for j in range(1, m.njoints)
                     if not children[j] and j not in foot_joints and m.inertias[j].mass > 0.0]
        self.loads = [m.getFrameId(f) for f in LOAD_FRAMES if m.existFrame(f)]

    @staticmethod
    def _side(name: str) -> str:
        return "left" if name.startswith("Left") else "right" if name.startswith("Right") else "mid"

    def lines(self, q_motion: np.ndarray) -> list[tuple[np.ndarray, str]]:
        """Polylines (k, 3) in the world with their side, for the motion-ordered configuration."""
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, np.asarray(q_motion, dtype=float)[self.perm])
        out = [(np.array([d.oMi[p].translation, d.oMi[c].translation]), s) for p, c, s in self.segments
               if np.linalg.norm(d.oMi[p].translation - d.oMi[c].translation) > 1e-6]
        out += [(np.array([d.oMi[j].translation, d.oMi[j].act(tip)]), s) for j, tip, s in self.tips]
        for side, (ankle, ids, mtp) in self.feet.items():
            heel, mid, toe = (d.oMf[i].translation for i in ids)
            out.append((np.array([d.oMi[ankle].translation, heel, mid, toe, d.oMi[mtp].translation,
                                  d.oMi[ankle].translation]), side))
        return out

    def load_points(self) -> np.ndarray:
        """Where the carried loads sit (after ``lines``), (k, 3)."""
        return np.array([self.data.oMf[f].translation for f in self.loads]).reshape(-1, 3)

    def pelvis(self) -> np.ndarray:
        return np.array(self.data.oMi[self.model.getJointId("GR3")].translation)


def _interp_q(m: Motion, frac: float) -> tuple[np.ndarray, float]:
    t = np.asarray(m.time_s, dtype=float)
    tt = t[0] + frac * (t[-1] - t[0])
    q = np.asarray(m.q, dtype=float)
    return np.array([np.interp(tt, t, q[:, i]) for i in range(q.shape[1])]), tt


def plot_slices(motion: Motion, label: str, fractions: Sequence[float] = SLICE_FRACTIONS,
                frontal: bool = True) -> Figure:
    """Stick figures at the given fractions of T: sagittal (x-z, seen from the right side) above, frontal
    (y-z, seen from the front) below. The far side is drawn lighter and behind, for depth."""
    stick = StickModel(motion)
    rows = 2 if frontal else 1
    with mpl.rc_context(STYLE):
        fig = _new_figure(WIDTH_IN, 2.1 * rows + 0.9)
        axes = np.atleast_2d(fig.subplots(rows, len(fractions), squeeze=False, sharey=True))
        for c, frac in enumerate(fractions):
            q, tt = _interp_q(motion, frac)
            polylines = stick.lines(q)
            pel = stick.pelvis()
            views = [("sagittal", 0, 1, "x forward (m)")]  # seen from the right: the left side is far
            if frontal:
                views.append(("frontal", 1, 0, "y left (m)"))  # seen from the front: the back is far
            for r, (view, h_axis, depth_axis, xlabel) in enumerate(views):
                ax = axes[r, c]
                for pts, side in sorted(polylines, key=lambda ps: -ps[0][:, depth_axis].mean()
                                        if view == "sagittal" else ps[0][:, depth_axis].mean()):
                    far = (side == "left") if view == "sagittal" else False
                    ax.plot(pts[:, h_axis], pts[:, 2], "-o", color=SIDE_COLOURS[side], ms=1.5,
                            lw=1.0 if far else 1.6, alpha=0.45 if far else 1.0, solid_capstyle="round")
                loads = stick.load_points()
                if len(loads):
                    ax.plot(loads[:, h_axis], loads[:, 2], "s", color="tab:green", ms=5, alpha=0.8, zorder=5)
                ax.axhline(0.0, color="0.35", lw=1.0)
                ax.set_xlim(pel[h_axis] - 0.7, pel[h_axis] + 0.7)
                ax.set_ylim(-0.05, 2.0)
                ax.set_aspect("equal")
                ax.xaxis.set_major_locator(MaxNLocator(3))
                ax.set_xlabel(xlabel)
                if c == 0:
                    ax.set_ylabel(f"{view}\nz up (m)")
                if r == 0:
                    ax.set_title(f"{100 * frac:.0f} % T\nt = {tt:.2f} s")
        handles = [mpl.lines.Line2D([], [], color=SIDE_COLOURS[s], lw=2, label=f"{s} side") for s in SIDES]
        handles.append(mpl.lines.Line2D([], [], color=SIDE_COLOURS["mid"], lw=2, label="trunk, head"))
        if stick.loads:
            handles.append(mpl.lines.Line2D([], [], color="tab:green", marker="s", ls="", ms=5, label="load CoM"))
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), frameon=False)
        fig.suptitle(f"{label}: stick figures at {', '.join(f'{100 * f:.0f}' for f in fractions)} % T")
    return fig


# ---------------------------------------------------------------------------------------------------------
def name_list(labels: Sequence[str]) -> str:
    return ", ".join(labels) if len(labels) <= 4 else f"{len(labels)} motions"


def slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", label).strip("_").lower() or "motion"


FIGURE_NAMES = ("joint_torques.png", "joint_angles.png", "grf.png")
PER_KG_NAME = "joint_torques_per_kg.png"
FLAG = "AUDIT FAILED"  # added to the legend label of a motion whose physics audit failed


def figure_set(motions: Motion | Sequence[Motion], labels: Sequence[str] | None = None, *,
               torque_per_kg: bool = False, slices: bool = True,
               flagged: Sequence[bool] | None = None) -> list[tuple[str, Callable[[], Figure]]]:
    """The figures :func:`save_figures` writes, as (file name, function drawing it) pairs, in its order."""
    motions = [motions] if hasattr(motions, "time_s") else list(motions)  # a Motion or a RecordedMotion
    if not motions:
        raise ValueError("save_figures needs at least one motion")
    labels = [str(x) for x in labels] if labels is not None else [m.task_id for m in motions]
    if len(labels) != len(motions):
        raise ValueError(f"{len(motions)} motions but {len(labels)} labels")
    flagged = [False] * len(motions) if flagged is None else [bool(f) for f in flagged]
    if len(flagged) != len(motions):
        raise ValueError(f"{len(motions)} motions but {len(flagged)} flags")
    shown = [f"{lab} ({FLAG})" if bad else lab for lab, bad in zip(labels, flagged)]
    figs: list[tuple[str, Callable[[], Figure]]] = [
        (FIGURE_NAMES[0], lambda: plot_joints(motions, shown, "torque")),
        (FIGURE_NAMES[1], lambda: plot_joints(motions, shown, "angle")),
        (FIGURE_NAMES[2], lambda: plot_grf(motions, shown))]
    if torque_per_kg:
        figs.append((PER_KG_NAME, lambda: plot_joints(motions, shown, "torque_per_kg")))
    if slices:
        used: set[str] = set()
        for m, lab, title in zip(motions, labels, shown):
            name = slug(lab)
            k, base = 2, name
            while name in used:
                name, k = f"{base}_{k}", k + 1
            used.add(name)
            figs.append((f"slices_{name}.png", lambda m=m, title=title: plot_slices(m, title)))
    return figs


def save_figures(motions: Motion | Sequence[Motion], labels: Sequence[str] | None = None,
                 out_dir: str | Path = ".", dpi: int = DPI, *, torque_per_kg: bool = False,
                 slices: bool = True, flagged: Sequence[bool] | None = None) -> list[Path]:
    """Write the figures of the motions, overlaid, to ``out_dir`` as PNG; ``labels`` (default: the task ids)
    name the motions in the legends, with " (AUDIT FAILED)" added for each motion ``flagged`` true. Returns
    the paths: ``FIGURE_NAMES`` in order, then ``PER_KG_NAME`` when ``torque_per_kg``, then one
    ``slices_<label>.png`` per motion when ``slices``. ``dpi`` below ``DPI`` is raised to it."""
    figs = figure_set(motions, labels, torque_per_kg=torque_per_kg, slices=slices, flagged=flagged)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, make in figs:  # one figure alive at a time: a 300 dpi canvas is tens of MB
        p = out / name
        make().savefig(p, dpi=max(int(dpi), DPI))
        paths.append(p)
    return paths
