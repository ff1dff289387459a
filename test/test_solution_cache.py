"""The solution cache: keys that change with the problem and only with it, atomic round trips."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.stride import build_stride_problem, plan_reference
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import Loads, build_human_model
from jog_prediction.reference import load_reference_stride
from jog_prediction.solver.solution_cache import SolutionCache, WarmStart, cache_root, problem_key, structure_key


def _problem(backpack_kg: float = 0.0, speed_mps: float = 2.0, **overrides):
    human = build_human_model(loads=Loads(backpack_kg=backpack_kg))
    plan = make_gait_plan(speed_mps=speed_mps, foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0,
                                                   **overrides})
    return build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings)


@pytest.fixture(scope="module")
def base():
    return _problem()


def test_the_key_follows_the_problem_not_the_time_limit(base):
    assert problem_key(_problem()) == problem_key(base)
    assert problem_key(dataclasses.replace(base, settings=dataclasses.replace(base.settings,
                                                                              max_wall_time_s=5.0))) == problem_key(base)
    # nor the options of a start from the cache (solver/ipopt.py _for_cached_start): the same NLP
    assert problem_key(dataclasses.replace(base, settings=dataclasses.replace(
        base.settings, cached_start_max_iter=7, cached_start_effort_hessian="gauss_newton"))) == problem_key(base)
    others = [_problem(backpack_kg=18.14), _problem(speed_mps=2.2), _problem(nodes=5),
              dataclasses.replace(base, settings=dataclasses.replace(base.settings, torque_margin=0.05))]
    keys = {problem_key(p) for p in others}
    assert problem_key(base) not in keys and len(keys) == len(others)


def test_store_then_load_returns_the_same_point_and_bad_files_are_ignored(base, tmp_path):
    cache = SolutionCache(tmp_path)
    assert cache.load(base) is None
    rng = np.random.default_rng(0)
    warm = WarmStart(rng.normal(size=12), rng.normal(size=12), rng.normal(size=30))
    path = cache.store(base, warm)
    assert path.parent == tmp_path and not list(tmp_path.glob("*.tmp"))
    got = cache.load(base)
    for a, b in ((got.x, warm.x), (got.lam_x, warm.lam_x), (got.lam_g, warm.lam_g)):
        np.testing.assert_array_equal(a, b)
    assert cache.load(_problem(backpack_kg=18.14)) is None
    path.write_bytes(b"not a zip file")
    assert cache.load(base) is None


def test_the_default_place_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("JOG_PREDICTION_CACHE", str(tmp_path))
    assert cache_root() == tmp_path / "solutions"
    assert SolutionCache().root == tmp_path / "solutions"


def test_a_task_with_other_loads_starts_from_the_nearest_stored_loads(base, tmp_path):
    cache = SolutionCache(tmp_path)
    rng = np.random.default_rng(2)
    unloaded = WarmStart(rng.normal(size=12), rng.normal(size=12), rng.normal(size=30))
    heavy = WarmStart(rng.normal(size=12), rng.normal(size=12), rng.normal(size=30))
    cache.store(base, unloaded)
    cache.store(_problem(backpack_kg=36.29), heavy)
    target = _problem(backpack_kg=10.0)
    assert structure_key(target) == structure_key(base) and problem_key(target) != problem_key(base)
    assert cache.load(target) is None  # not solved before ...
    got = cache.load_nearest(target)  # ... but 0 kg is nearer than 36.29 kg
    np.testing.assert_array_equal(got.x, unloaded.x)
    assert got.origin == "backpack 0 kg, left hand 0 kg"
    got = cache.load_nearest(_problem(backpack_kg=30.0))
    np.testing.assert_array_equal(got.lam_g, heavy.lam_g)
    assert "36.29" in got.origin
    # another speed or grid is another problem layout: no start from these
    assert structure_key(_problem(speed_mps=2.2)) != structure_key(base)
    assert cache.load_nearest(_problem(speed_mps=2.2)) is None
    assert cache.load_nearest(_problem(nodes=5)) is None
    # a file of the old format (no structure) is skipped, not an error
    np.savez(tmp_path / "stride_old.npz", x=unloaded.x, lam_x=unloaded.lam_x, lam_g=unloaded.lam_g)
    assert cache.load_nearest(target) is not None
