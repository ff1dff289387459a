"""The compiled scatter-adds that assemble the NLP's Jacobian and Hessian (solver/scatter.py) give numpy's sums to
the bit, so that the solver's path is the same with them as without."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.stride import build_stride_problem, plan_reference
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import build_human_model
from jog_prediction.reference import load_reference_stride
from jog_prediction.solver import scatter
from jog_prediction.solver.nlp import StrideNLP


@pytest.fixture
def with_numpy(monkeypatch):
    """Call it to make the kernels numpy's for the rest of the test."""
    def use():
        monkeypatch.setitem(scatter._state, "lib", None)
    return use


def _same_bits(a: np.ndarray, b: np.ndarray) -> None:
    assert a.shape == b.shape
    assert np.array_equal(a.view(np.int64), b.view(np.int64)), f"{np.count_nonzero(a != b)} entries differ"


def test_the_kernels_are_compiled_here():
    # the node functions are compiled with the same compiler: where they are, so are these
    assert scatter.compiled()


def test_each_kernel_sums_as_numpy_does(with_numpy):
    rng = np.random.default_rng(5)
    rows, m, c, size = 7, 30, 4, 500
    a = rng.normal(size=(rows, m + 3))
    w = rng.normal(size=(rows, m, c))
    target = rng.integers(0, size, size=w.size)  # repeated targets: the order of the sums shows
    dropped = np.where(rng.random(w.size) < 0.3, -1, target)  # negative: terms of rows the NLP leaves out
    src = rng.normal(size=(rows, 60))
    src_index = rng.permutation(60)[:25]
    dst_index = rng.permutation(90)[:25]
    source = rng.integers(0, src.size, size=2000)
    weights = rng.normal(size=2000)
    gather_target = rng.integers(0, size, size=2000)
    out = []
    for numpy_too in (False, True):
        if numpy_too:
            with_numpy()
        o1 = np.zeros(size)
        scatter.bincount_rows(o1, target, a, w)
        o4 = np.zeros(size)
        scatter.bincount_rows(o4, dropped, a, w)
        o2 = np.zeros(size)
        scatter.bincount_gather(o2, gather_target, src.reshape(-1), source, weights)
        d1 = np.ones((rows, 90))
        scatter.rows_scatter(d1, dst_index, src, src_index)
        d2 = np.full((rows, 90), np.nan)
        scatter.rows_scatter(d2, dst_index, src, src_index, add=False)
        d3 = np.ones((rows, 2, 90))[:, 1, :]  # rows of a larger array
        scatter.rows_scatter(d3, dst_index, src, src_index)
        out.append((o1, o2, d1, d2, d3, o4))
    for u, v in zip(*out):
        _same_bits(u, v)
    # what numpy itself computes
    np.testing.assert_array_equal(out[0][0], np.bincount(target, (a[:, :m, None] * w).ravel(), size))
    kept = dropped >= 0
    np.testing.assert_array_equal(out[0][5], np.bincount(dropped[kept], (a[:, :m, None] * w).ravel()[kept], size))
    assert np.isnan(out[0][3][:, np.setdiff1d(np.arange(90), dst_index)]).all()


def test_a_kernel_refuses_arrays_it_cannot_read():
    assert scatter.compiled()  # numpy's take any array
    with pytest.raises(ValueError, match="target: a C-contiguous int64"):
        scatter.bincount_gather(np.zeros(4), np.zeros(2, dtype=np.int32), np.ones(3), np.zeros(2, dtype=np.int64),
                                np.ones(2))
    with pytest.raises(ValueError, match="one source index per target"):
        scatter.rows_scatter(np.zeros((2, 3)), np.arange(2), np.zeros((2, 3)), np.arange(3))


@pytest.mark.parametrize("effort_hessian", ["gauss_newton", "exact"])
def test_the_nlps_jacobian_and_hessian_are_numpys_to_the_bit(with_numpy, effort_hessian):
    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0,
                                                   "effort_hessian": effort_hessian})
    human = build_human_model()
    plan = make_gait_plan(foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    problem = build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings)
    assert dataclasses.asdict(problem.settings)["effort_hessian"] == effort_hessian
    rng = np.random.default_rng(3)
    for rows in (None, StrideNLP.bounded_rows(problem, "contact_height,contact_velocity,unilateral,zmp")):
        nlp = StrideNLP(problem, rows=rows)
        points = [nlp.lift(problem.x0 + rng.normal(scale=0.05, size=problem.x0.size)) for _ in range(2)]
        lams = [rng.normal(size=nlp.ng) for _ in points]
        p = np.array([0.5, 0.5, 0.0])
        got = {}
        for kind in ("compiled", "numpy"):
            if kind == "numpy":
                with_numpy()
            got[kind] = []
            for x, lam in zip(points, lams):
                nlp._derivative_cache.clear()
                g, jac, h = np.zeros(nlp.ng), np.zeros(nlp.jac_sp.nnz()), np.zeros(nlp.hess_sp.nnz())
                nlp.jac_g(x, p, g, jac)
                nlp.hess_lag(x, p, np.array([0.8]), lam, h)
                got[kind] += [g, jac, h]
        for u, v in zip(got["compiled"], got["numpy"]):
            _same_bits(u, v)
        assert np.count_nonzero(got["compiled"][2]) > 0.5 * got["compiled"][2].size  # a Hessian with its entries
        scatter._state.pop("lib")  # compiled again for the next rows (monkeypatch restores it at the end)
        assert scatter.compiled()
