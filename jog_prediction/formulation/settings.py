"""Formulation and solver settings, loaded once from config/solver.yaml (the file documents each value)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import yaml

from ..resources import config_path, read_parsed


@dataclass(frozen=True)
class StageSettings:
    name: str
    tracking: float
    effort: float
    constraints: str = "all"  # "kinematic": contact, continuity and joint limits only; "all": every block
    # Continuation on the strength: the torque rows allow this multiple of the limits (1 = the real ones).
    torque_limit_scale: float = 1.0
    nodes: int | None = None  # this stage's time nodes (None: the formulation's); same control points
    symmetry: float = 0.0  # w3 of the left step's position symmetry f3 (eq. 3.5); 0 elsewhere
    # IPOPT's first factorisation of each iteration carries a Hessian perturbation (its last one, decreased)
    # instead of none (solver/ipopt.py, _with_free_variable; config/solver.yaml says where and why)
    perturbed_first_try: bool = False


@dataclass(frozen=True)
class FormulationSettings:
    control_points: int = 9
    nodes: int = 21
    tracking_quadrature_per_span: int = 4
    contact_height_band_m: float = 0.001
    contact_speed_band_mps: float = 0.01
    contact_position_band_m: float = 0.002
    contact_roll_band_rad: float = 0.087
    # gaits whose stance feet keep their unloaded contact points not below their loaded ones (contact_order rows)
    contact_order_gaits: tuple[str, ...] = ()
    single_support_min_fz_bw: float = 0.0
    min_load_transfer_clearance_s: float = 0.02
    # Per gait: the vertical load of a foot in single support rises until the first fraction of its stance and
    # falls from the second one on (the vertical_load_shape rows); a gait not listed has no such rows
    vertical_load_peak_window: tuple[tuple[str, tuple[float, float]], ...] = ()
    # Per gait: the stance foot's fore-aft force (along its sole) brakes (<= 0) before the first fraction of its
    # stance and propels (>= 0) after the second (the fore_aft_shape rows)
    fore_aft_switch_window: tuple[tuple[str, tuple[float, float]], ...] = ()
    # Per gait: intervals (u0, u1, sign, change) of a foot's stance fraction over which its vertical force rises
    # (+1) or falls (-1), double supports included, by at least change (BW) from the interval's first node to its
    # last (the stance_load_shape rows); a gait not listed has no such rows
    stance_load_shape: tuple[tuple[str, tuple[tuple[float, float, int, float], ...]], ...] = ()

    def shape_window(self, name: str, gait: str) -> tuple[float, float] | None:
        """``vertical_load_peak_window`` or ``fore_aft_switch_window`` of ``gait`` (None: no rows)."""
        return dict(getattr(self, name)).get(gait)
    torque_margin: float = 0.0
    friction_pyramid_mu: float = 0.7
    zmp_margin_m: float = 0.01
    zmp_lateral_inset_m: float = 0.0
    strength_effort_cap: bool = False  # effort_cap rows: the strength DOFs' torques within the URDF effort limits
    acceleration_continuity_epsilon: float = 1.0
    double_support_fz_regularisation_bw: float = 0.02
    flight_wrench_band_bw: float = 0.005
    kinematic_rate_hz: float = 100.0
    transfer_refinement_s: tuple[float, ...] = (0.002, 0.005, 0.01, 0.02)
    event_refinement_s: tuple[float, ...] = ()  # extra dynamic nodes this long after every gait event
    reference_keep_surge: bool = True
    # On a curve: the reference's whole body leaned into the turn about the path's line on the ground, by the lean
    # of a body whose ground force passes through its centre of mass (formulation/stride.py turn_lean_rad; the
    # trial is a straight jog, upright); the curves set it (config/solver.yaml curved.formulation)
    reference_turn_lean: bool = False
    # "events": each body part's reference read at its contact-event-aligned trial phase (reference/alignment.py);
    # "uniform": every DOF at t / T
    reference_time_alignment: str = "events"
    tracking_dof_weights: tuple[tuple[str, float], ...] = ()  # (DOF name, weight); the others weigh 1
    # The weight of an untracked DOF's squared distance from its neutral value 0 (the reference's value there) in
    # the same integral; 0: they move freely (config/solver.yaml says what a weight does)
    untracked_neutral_weight: float = 0.0
    # DOFs whose tracking error has its (quadrature-weighted) mean removed: their shape is tracked, not their level
    tracking_mean_free_dofs: tuple[str, ...] = ()
    stages: tuple[StageSettings, ...] = (StageSettings("tracking", 1.0, 0.0), StageSettings("tracking+effort", 0.5, 0.5))
    # "exact": the Lagrangian Hessian of the effort term with the torques' second derivatives; "gauss_newton":
    # 2 J_tau' J_tau only (config/solver.yaml says why)
    effort_hessian: str = "exact"
    # C compiler flags for the node functions and their derivatives (CasADi's C code, compiled once per machine and
    # settings, every subject and load alike, cached on disk: dynamics/codegen.py); "": CasADi's SX virtual machine. JOG_PREDICTION_COMPILE
    # overrides it ("0": none, "1": -O1, or the flags)
    compile_node_functions: str = ""
    # The same choice for a last stage started from a cached solution (solver/solution_cache.py), which is near a
    # solution already; and the most IPOPT iterations it may take before the full staged solve takes over
    cached_start_effort_hessian: str = "exact"
    cached_start_max_iter: int = 1000
    # A Gauss-Newton stage that has stalled: its objective within this relative change over this many iterations
    # while its rows hold within this violation. It then goes on with the exact Hessian from its last primal-dual
    # iterate (solver/ipopt.py), as after IPOPT's max_iter. A window of 0: no such test
    gauss_newton_stall_window: int = 0
    gauss_newton_stall_objective_change: float = 1e-3
    gauss_newton_stall_violation: float = 1e-2
    cached_start_mu_init: float = 0.0  # IPOPT's initial barrier parameter from a near start; 0: ipopt_warm_start's
    cached_start_near_violation: float = 0.0  # a near start's largest row violation on the new task
    # IPOPT's perturb_dec_fact where the last stage runs as from a cached solution (a cached start, a refinement, an
    # exact continuation); 0: the ipopt section's
    cached_start_perturb_dec_fact: float = 0.0
    # re-solves of the last stage with dynamic nodes added where the audit found a limit exceeded between the
    # nodes (pipeline.predict, straight and curved strides); 0: none
    between_node_refinements: int = 0
    # The one-step formulation (thesis ch. 3): the stages of its left step and of its right step (their nodes
    # counted per stride, like ``nodes``: a step takes half), and the acceleration slack of its boundary rows
    step_left_stages: tuple[StageSettings, ...] = ()
    step_right_stages: tuple[StageSettings, ...] = ()
    step_acceleration_epsilon: float = 0.0
    step_junction_position_band_m: float = 0.001  # the contact position band at a step's ends
    step_end_tolerance: float = 0.0  # the right step's end posture within this of the left step's start
    # (name, value) of the formulation settings both steps use instead of the stride's (config step.formulation)
    step_formulation: tuple[tuple[str, Any], ...] = ()
    # (name, value) of the formulation settings the strides on a curve (cw, ccw) use instead of the straight
    # stride's (config curved.formulation)
    curved_formulation: tuple[tuple[str, Any], ...] = ()
    # (name, value) of the formulation settings a walk's problems (gait "walk", stride or step) use instead of the
    # jog's (config walk.formulation)
    walk_formulation: tuple[tuple[str, Any], ...] = ()
    ipopt: tuple[tuple[str, Any], ...] = ()
    ipopt_warm_start: tuple[tuple[str, Any], ...] = ()  # extra IPOPT options of the stages after the first
    max_wall_time_s: float = 300.0
    sample_rate_hz: float = 200.0

    def for_gait(self, gait: str) -> "FormulationSettings":
        """The settings of a ``gait``'s problems: ``walk_formulation`` over these for a walk (config/solver.yaml
        ``walk``), these for a jog."""
        return dataclasses.replace(self, **dict(self.walk_formulation)) if gait == "walk" else self

    def on_curve(self) -> "FormulationSettings":
        """The settings of a stride on a curve (cw, ccw): ``curved_formulation`` over these (config/solver.yaml
        ``curved``)."""
        return dataclasses.replace(self, **dict(self.curved_formulation))

    @classmethod
    def load(cls, path: str | None = None, overrides: Mapping[str, Any] | None = None) -> "FormulationSettings":
        cfg = read_parsed(path or config_path("solver.yaml"), yaml.safe_load, "yaml")
        form = dict(cfg.get("formulation", {}))
        ipopt = dict(cfg.get("ipopt", {}))
        wall = float(ipopt.pop("max_wall_time_s", cls.max_wall_time_s))
        def stage_list(entries) -> tuple[StageSettings, ...]:
            out = tuple(StageSettings(str(s["name"]), float(s["tracking"]), float(s["effort"]),
                                      str(s.get("constraints", "all")), float(s.get("torque_limit_scale", 1.0)),
                                      int(s["nodes"]) if s.get("nodes") is not None else None,
                                      float(s.get("symmetry", 0.0)), _flag(s, "perturbed_first_try"))
                        for s in entries or [])
            for st in out:
                if not st.torque_limit_scale >= 1.0:
                    raise ValueError(f"config/solver.yaml: stage {st.name}: torque_limit_scale must be >= 1")
                if not st.symmetry >= 0.0:
                    raise ValueError(f"config/solver.yaml: stage {st.name}: symmetry must be >= 0")
            return out

        stages = stage_list(cfg.get("stages", []))
        step = dict(cfg.get("step", {}) or {})
        unknown_step = set(step) - {"left_stages", "right_stages", "acceleration_epsilon", "junction_position_band_m",
                                      "end_tolerance", "formulation"}
        if unknown_step:
            raise ValueError(f"config/solver.yaml: unknown step settings {sorted(unknown_step)}")
        curved = dict(cfg.get("curved", {}) or {})
        unknown_curved = set(curved) - {"formulation", "stages"}
        if unknown_curved:
            raise ValueError(f"config/solver.yaml: unknown curved settings {sorted(unknown_curved)}")
        walk = dict(cfg.get("walk", {}) or {})
        if set(walk) - {"formulation", "stages"}:
            raise ValueError(f"config/solver.yaml: unknown walk settings {sorted(set(walk) - {'formulation', 'stages'})}")
        walk_form = _hashable(dict(walk.get("formulation", {}) or {}))
        if walk.get("stages"):
            walk_form["stages"] = stage_list(walk["stages"])
        step_form = _hashable(dict(step.get("formulation", {}) or {}))
        curved_form = _hashable(dict(curved.get("formulation", {}) or {}))
        if curved.get("stages"):
            curved_form["stages"] = stage_list(curved["stages"])
        known = {f.name for f in dataclasses.fields(cls)}
        for where, mapping in (("step", step_form), ("curved", curved_form), ("walk", walk_form)):
            bad = sorted(set(mapping) - known)
            if bad:
                raise ValueError(f"config/solver.yaml: {where}.formulation: unknown formulation settings {bad}")
        unknown = set(form) - known
        if unknown:
            raise ValueError(f"config/solver.yaml: unknown formulation settings {sorted(unknown)}")
        kwargs: dict[str, Any] = dict(form)
        if "tracking_dof_weights" in kwargs:
            from ..model.joints import DOF_INDEX

            raw = dict(kwargs["tracking_dof_weights"] or {})
            bad = sorted(set(raw) - set(DOF_INDEX))
            if bad:
                raise ValueError(f"config/solver.yaml: tracking_dof_weights names unknown DOFs {bad}")
            if any(not float(v) >= 0.0 for v in raw.values()):
                raise ValueError("config/solver.yaml: tracking_dof_weights must be >= 0")
            kwargs["tracking_dof_weights"] = tuple((k, float(v)) for k, v in raw.items())
        if "tracking_mean_free_dofs" in kwargs:
            from ..model.joints import DOF_INDEX

            names = tuple(str(v) for v in (kwargs["tracking_mean_free_dofs"] or ()))
            bad = sorted(set(names) - set(DOF_INDEX))
            if bad:
                raise ValueError(f"config/solver.yaml: tracking_mean_free_dofs names unknown DOFs {bad}")
            kwargs["tracking_mean_free_dofs"] = names
        if kwargs.get("reference_time_alignment", "events") not in ("events", "uniform"):
            raise ValueError("config/solver.yaml: reference_time_alignment must be 'events' or 'uniform', got "
                             f"{kwargs['reference_time_alignment']!r}")
        if not isinstance(kwargs.get("compile_node_functions", ""), str):
            raise ValueError("config/solver.yaml: compile_node_functions must be the compiler flags as text (\"-O1\"; "
                             f"\"\": not compiled), got {kwargs['compile_node_functions']!r}")
        for key in ("effort_hessian", "cached_start_effort_hessian"):
            if kwargs.get(key, "exact") not in ("exact", "gauss_newton"):
                raise ValueError(f"config/solver.yaml: {key} must be 'exact' or 'gauss_newton', got {kwargs[key]!r}")
        if "cached_start_max_iter" in kwargs:
            if not (isinstance(kwargs["cached_start_max_iter"], int) and kwargs["cached_start_max_iter"] >= 1):
                raise ValueError("config/solver.yaml: cached_start_max_iter must be an integer >= 1, got "
                                 f"{kwargs['cached_start_max_iter']!r}")
        if "between_node_refinements" in kwargs:
            value = kwargs["between_node_refinements"]
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError("config/solver.yaml: between_node_refinements must be an integer >= 0, got "
                                 f"{value!r}")
        if "gauss_newton_stall_window" in kwargs:
            value = kwargs["gauss_newton_stall_window"]
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError("config/solver.yaml: gauss_newton_stall_window must be an integer >= 0, got "
                                 f"{value!r}")
        for key in ("gauss_newton_stall_objective_change", "gauss_newton_stall_violation"):
            if key in kwargs:
                value = kwargs[key]
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not float(value) > 0.0:
                    raise ValueError(f"config/solver.yaml: {key} must be a number > 0 (YAML reads 1e-3 as text: "
                                     f"write 1.0e-3), got {value!r}")
                kwargs[key] = float(value)
        for key in ("cached_start_mu_init", "cached_start_near_violation", "cached_start_perturb_dec_fact"):
            if key in kwargs:
                value = kwargs[key]
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= float(value) < 1.0:
                    raise ValueError(f"config/solver.yaml: {key} must be a number in [0, 1) (YAML reads 1e-5 as "
                                     f"text: write 1.0e-5), got {value!r}")
                kwargs[key] = float(value)
        for key in ("vertical_load_peak_window", "fore_aft_switch_window"):
            if key not in kwargs:
                continue
            raw = kwargs[key] or {}
            if not isinstance(raw, Mapping):
                raise ValueError(f"config/solver.yaml: {key} must map gaits to [a, b], got {raw!r}")
            windows = []
            for gait, value in raw.items():
                win = tuple(float(v) for v in value) if isinstance(value, (list, tuple)) else ()
                if len(win) != 2 or not 0.0 <= win[0] <= win[1] <= 1.0:
                    raise ValueError(f"config/solver.yaml: {key}.{gait} must be [a, b] with 0 <= a <= b <= 1, "
                                     f"got {value!r}")
                windows.append((str(gait), win))
            kwargs[key] = tuple(sorted(windows))
        if "stance_load_shape" in kwargs:
            raw = kwargs["stance_load_shape"] or {}
            if not isinstance(raw, Mapping):
                raise ValueError(f"config/solver.yaml: stance_load_shape must map gaits to [[u0, u1, sign], ...], "
                                 f"got {raw!r}")
            shapes = []
            for gait, value in raw.items():
                intervals = []
                for item in value if isinstance(value, (list, tuple)) else [value]:
                    item = list(item) + [0.0] if isinstance(item, (list, tuple)) and len(item) == 3 else item
                    ok = isinstance(item, (list, tuple)) and len(item) == 4 and item[2] in (1, -1) \
                        and not isinstance(item[2], bool) \
                        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in item) \
                        and 0.0 <= item[0] < item[1] <= 1.0 and 0.0 <= item[3] < 1.0
                    if not ok:
                        raise ValueError(f"config/solver.yaml: stance_load_shape.{gait}: each interval must be "
                                         "[u0, u1, sign] or [u0, u1, sign, change] with 0 <= u0 < u1 <= 1, sign 1 "
                                         f"or -1 and 0 <= change < 1 (BW), got {item!r}")
                    intervals.append((float(item[0]), float(item[1]), int(item[2]), float(item[3])))
                intervals.sort()
                if any(a[1] > b[0] for a, b in zip(intervals[:-1], intervals[1:])):
                    raise ValueError(f"config/solver.yaml: stance_load_shape.{gait}: the intervals overlap")
                shapes.append((str(gait), tuple(intervals)))
            kwargs["stance_load_shape"] = tuple(sorted(shapes))
        if "untracked_neutral_weight" in kwargs:
            value = kwargs["untracked_neutral_weight"]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not float(value) >= 0.0:
                raise ValueError(f"config/solver.yaml: untracked_neutral_weight must be a number >= 0, got {value!r}")
            kwargs["untracked_neutral_weight"] = float(value)
        if "contact_order_gaits" in kwargs:
            kwargs["contact_order_gaits"] = tuple(str(g) for g in (kwargs["contact_order_gaits"] or ()))
        for key in ("transfer_refinement_s", "event_refinement_s"):
            if key in kwargs:
                kwargs[key] = tuple(float(v) for v in kwargs[key] or ())
        kwargs.update(ipopt=tuple(sorted(ipopt.items())), max_wall_time_s=wall,
                      ipopt_warm_start=tuple(sorted(dict(cfg.get("ipopt_warm_start", {}) or {}).items())),
                      sample_rate_hz=float(cfg.get("sampling", {}).get("rate_hz", cls.sample_rate_hz)))
        if stages:
            kwargs["stages"] = stages
        kwargs.update(step_left_stages=stage_list(step.get("left_stages")),
                      step_right_stages=stage_list(step.get("right_stages")),
                      step_acceleration_epsilon=float(step.get("acceleration_epsilon", 0.0)),
                      step_junction_position_band_m=float(step.get("junction_position_band_m", 0.001)),
                      step_end_tolerance=float(step.get("end_tolerance", 0.0)),
                      step_formulation=tuple(sorted(step_form.items())),
                      curved_formulation=tuple(sorted(curved_form.items())),
                      walk_formulation=tuple(sorted(walk_form.items())))
        settings = cls(**kwargs)
        if overrides:
            settings = dataclasses.replace(settings, **dict(overrides))
        return settings


def _hashable(mapping: dict[str, Any]) -> dict[str, Any]:
    """YAML lists as tuples (settings are frozen and hashed: the node functions are kept per settings)."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in mapping.items()}


def _flag(stage: Mapping[str, Any], key: str) -> bool:
    """A stage entry's boolean ``key`` (false when absent); anything but a YAML boolean is an error."""
    value = stage.get(key, False)
    if not isinstance(value, bool):
        raise ValueError(f"config/solver.yaml: stage {stage.get('name')}: {key} must be true or false, got {value!r}")
    return value
