"""The Hessian's products and scatter-adds run in chunks on both cores (solver/chunks.py): every index once, an error
raised after all chunks finished, and the NLP's Hessian the same to the bit as on one core."""
from __future__ import annotations

import threading

import numpy as np
import pytest

from jog_prediction.formulation.settings import FormulationSettings
from jog_prediction.formulation.stride import build_stride_problem, plan_reference
from jog_prediction.gait.feet import FootLayout
from jog_prediction.gait.plan import make_gait_plan
from jog_prediction.model import build_human_model
from jog_prediction.reference import load_reference_stride
from jog_prediction.solver.chunks import bounds, run_chunks
from jog_prediction.solver.nlp import StrideNLP


@pytest.mark.parametrize("n, parts", [(83, 2), (12, 2), (7, 3), (1, 2), (0, 2), (5, 1), (3, 8)])
def test_chunks_cover_the_range_once_in_order(n, parts):
    chunks = bounds(n, parts)
    assert [i for a, b in chunks for i in range(a, b)] == list(range(n))
    assert len(chunks) == min(parts, n) and all(b > a for a, b in chunks)
    sizes = [b - a for a, b in chunks]
    assert not sizes or max(sizes) - min(sizes) <= 1


def test_run_chunks_runs_every_chunk_and_uses_another_thread():
    seen = np.zeros(40, dtype=int)
    threads = set()

    def body(a, b):
        seen[a:b] += 1
        threads.add(threading.get_ident())

    run_chunks(body, seen.size, 2)
    assert np.all(seen == 1) and len(threads) == 2 and threading.get_ident() in threads
    run_chunks(body, seen.size, 1)  # one chunk: in this thread only
    assert np.all(seen == 2)


def test_run_chunks_waits_for_the_others_before_it_raises():
    done = []

    def body(a, b):
        if a == 0:
            raise ValueError("first chunk")
        threading.Event().wait(0.2)
        done.append((a, b))

    with pytest.raises(ValueError, match="first chunk"):
        run_chunks(body, 10, 2)
    assert done == [(5, 10)]


@pytest.fixture(scope="module")
def nlps_on_one_and_two_cores():
    settings = FormulationSettings.load(overrides={"nodes": 4, "control_points": 9, "kinematic_rate_hz": 50.0})
    human = build_human_model()
    plan = make_gait_plan(foot_layout=FootLayout.from_model(human))
    ref = load_reference_stride(human)
    problem = build_stride_problem(human, plan, plan_reference(ref, plan, settings), ref.tracked, settings)
    return problem, StrideNLP(problem, threads=1), StrideNLP(problem, threads=2)


@pytest.mark.parametrize("weights", [(0.5, 0.5, 0.0), (1.0, 0.0, 0.0)])
def test_the_hessian_on_two_cores_is_the_one_core_hessian_to_the_bit(nlps_on_one_and_two_cores, weights):
    problem, one, two = nlps_on_one_and_two_cores
    rng = np.random.default_rng(11)
    dense = [gr for gr in two.groups if gr.hess_dense]
    # more than one chunk of nodes and of spans, and the effort's J'J made in them
    assert dense and dense[0].N > 1 and len(dense[0].span_first) > 1 and dense[0].numeric_effort
    for _ in range(2):
        x = one.lift(problem.x0 + rng.normal(scale=0.05, size=problem.x0.size))
        lam = rng.normal(size=one.ng)
        h1, h2 = np.zeros(one.hess_sp.nnz()), np.zeros(two.hess_sp.nnz())
        one.hess_lag(x, np.array(weights), np.array([0.8]), lam, h1)
        two.hess_lag(x, np.array(weights), np.array([0.8]), lam, h2)
        assert np.count_nonzero(h1) > 0.3 * h1.size  # the constraints' curvature, and the effort's where weighed
        assert np.array_equal(h1.view(np.int64), h2.view(np.int64)), f"{np.count_nonzero(h1 != h2)} entries differ"


# Python warns of any fork in a process with threads: this test forks one on purpose (the pool's worker)
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded, use of fork:DeprecationWarning")
def test_a_forked_child_runs_its_chunks_on_a_pool_of_its_own():
    import os

    run_chunks(lambda a, b: None, 4, 2)  # the parent's pool exists
    pid = os.fork()
    if pid == 0:  # the child: the parent's worker thread is not here
        seen = []
        try:
            run_chunks(lambda a, b: seen.append((a, b)), 4, 2)
            os._exit(0 if sorted(seen) == [(0, 2), (2, 4)] else 1)
        except BaseException:
            os._exit(2)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
