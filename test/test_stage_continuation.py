"""A stage that reaches IPOPT's max_iter with the Gauss-Newton effort Hessian, or stalls, goes on from its last
primal-dual iterate with the exact one (solver/ipopt.py, config/solver.yaml cached_start_effort_hessian,
gauss_newton_stall_*): real IPOPT runs of a small problem, stopped by tiny iteration limits and stall windows."""
from __future__ import annotations

import dataclasses

import pytest

from jog_prediction.formulation.settings import FormulationSettings, StageSettings
from jog_prediction.formulation.stride import build_stride_problem, plan_reference
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import build_human_model
from jog_prediction.reference import load_reference_stride
from jog_prediction.solver.ipopt import EXACT_CONTINUATION, STALLED, _stalled, solve_stride

GROUND = "contact_height,contact_velocity,contact_position,contact_roll,unilateral,friction,zmp,flight_wrench"


def _problem(effort_hessian: str, max_iter: int, cached_max_iter: int, **stall):
    human = build_human_model()
    plan = make_gait_plan(foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0})
    ipopt = dict(settings.ipopt) | {"max_iter": max_iter}
    settings = dataclasses.replace(settings, stages=(StageSettings("ground", 0.5, 0.5, GROUND),),
                                   effort_hessian=effort_hessian, cached_start_max_iter=cached_max_iter,
                                   ipopt=tuple(sorted(ipopt.items())), **stall)
    return build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings)


@pytest.mark.parametrize("effort_hessian", ["gauss_newton", "exact"])
def test_a_stage_at_max_iter_goes_on_with_the_exact_hessian_from_its_last_iterate(effort_hessian):
    seen = []
    sol = solve_stride(_problem(effort_hessian, max_iter=3, cached_max_iter=2),
                       lambda p: seen.append((p.stage, p.iteration, p.objective)))
    stages = sol.summary.stages
    assert stages[0].name == "ground" and stages[0].return_status == "Maximum_Iterations_Exceeded"
    assert stages[0].iterations == 3
    assert not sol.summary.success and sol.final is None
    if effort_hessian == "exact":  # nothing to switch to: the stage's failure stands
        assert len(stages) == 1 and sol.summary.message.startswith("stage ground: IPOPT Maximum_Iterations_Exceeded")
        return
    assert [s.name for s in stages] == ["ground", "ground" + EXACT_CONTINUATION]
    assert stages[1].iterations == 2 and stages[1].return_status == "Maximum_Iterations_Exceeded"
    assert sol.summary.iterations == 5
    assert sol.summary.message.startswith(f"stage ground{EXACT_CONTINUATION}: IPOPT Maximum_Iterations_Exceeded")
    # the continuation starts where the stage stopped: its first reported objective is the stage's last one
    first = [o for st, it, o in seen if st == "ground" + EXACT_CONTINUATION and it == 0]
    assert first and first[0] == pytest.approx(stages[0].objective, rel=1e-9, abs=1e-12)
    # and the progress names it, for the command line and the node's feedback
    assert {st for st, _, _ in seen} == {"ground", "ground" + EXACT_CONTINUATION}


def test_a_gauss_newton_stage_that_stalls_goes_on_with_the_exact_hessian_from_its_last_iterate():
    # every iterate counts as stalled here (any objective change, any violation): the test fires after the window
    stall = dict(gauss_newton_stall_window=2, gauss_newton_stall_objective_change=1e9, gauss_newton_stall_violation=1e9)
    seen = []
    sol = solve_stride(_problem("gauss_newton", max_iter=50, cached_max_iter=2, **stall),
                       lambda p: seen.append((p.stage, p.iteration, p.objective)))
    stages = sol.summary.stages
    assert [s.name for s in stages] == ["ground", "ground" + EXACT_CONTINUATION]
    assert stages[0].return_status == STALLED and not stages[0].success
    assert [it for st, it, _ in seen if st == "ground"] == [0, 1, 2]  # the window's 2 iterations after the first
    assert stages[1].iterations == 2  # the continuation is not watched: its own limit ends it
    first = [o for st, it, o in seen if st == "ground" + EXACT_CONTINUATION and it == 0]
    assert first and first[0] == pytest.approx(stages[0].objective, rel=1e-9, abs=1e-12)
    # the exact Hessian has nothing to switch to: the same settings do not stop it
    exact = solve_stride(_problem("exact", max_iter=4, cached_max_iter=2, **stall))
    assert [(s.name, s.iterations, s.return_status) for s in exact.summary.stages] == [
        ("ground", 4, "Maximum_Iterations_Exceeded")]


def test_the_exact_continuation_runs_on_its_stages_nlp_with_the_exact_effort_hessian(monkeypatch):
    from jog_prediction.solver import ipopt as ipopt_module

    made = []

    class CountedNLP(ipopt_module.StrideNLP):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            made.append(self)

    monkeypatch.setattr(ipopt_module, "StrideNLP", CountedNLP)
    monkeypatch.setattr(ipopt_module, "_KEPT_NLP", [])  # no NLP of an earlier solve to start with
    seen = set()

    def progress(p):  # which effort Hessian each stage's NLP assembles while it runs
        seen.add((p.stage, tuple(gr.gauss_newton_effort for gr in made[-1].groups if gr.numeric_effort)))

    sol = solve_stride(_problem("gauss_newton", max_iter=3, cached_max_iter=2), progress)
    assert [s.name for s in sol.summary.stages] == ["ground", "ground" + EXACT_CONTINUATION]
    assert len(made) == 1  # built once: the continuation has the stage's grid and rows
    assert seen == {("ground", (True,)), ("ground" + EXACT_CONTINUATION, (False,))}


def test_the_stall_test_wants_a_flat_objective_and_rows_that_hold_over_the_whole_window():
    settings = dataclasses.replace(FormulationSettings.load(), gauss_newton_stall_window=3,
                                   gauss_newton_stall_objective_change=1e-3, gauss_newton_stall_violation=1e-2)
    flat = [(5.0, 1.0), (1.0431, 5e-3), (1.0432, 1e-3), (1.0429, 2e-3), (1.0430, 9e-3)]
    assert _stalled(flat, settings)
    assert not _stalled(flat[1:4], settings)  # the window not full yet
    assert not _stalled(flat[:-1] + [(1.0430, 2e-2)], settings)  # a row out by 2e-2
    assert not _stalled(flat[:-1] + [(1.0400, 1e-3)], settings)  # 0.3 % lower: still descending
    assert not _stalled(flat[:-1] + [(float("nan"), 1e-3)], settings)
    assert not _stalled(flat, dataclasses.replace(settings, gauss_newton_stall_window=0))  # 0: off


@pytest.mark.parametrize("key, value", [("gauss_newton_stall_window", -1), ("gauss_newton_stall_window", 2.5),
                                        ("gauss_newton_stall_objective_change", 0.0),
                                        ("gauss_newton_stall_violation", "1e-2")])
def test_a_bad_stall_setting_is_an_error_that_names_it(tmp_path, key, value):
    import yaml

    from jog_prediction.resources import config_path

    cfg = yaml.safe_load(config_path("solver.yaml").read_text())
    cfg["formulation"][key] = value
    path = tmp_path / "solver.yaml"
    path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match=key):
        FormulationSettings.load(str(path))
