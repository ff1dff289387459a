"""A primal-dual point carried from a stride problem to the same problem on a finer time grid: the same nodes
plus extra ones. A refinement of the last stage (pipeline.predict, config/solver.yaml between_node_refinements)
starts from it, so that IPOPT resumes where the solution was instead of converging anew: from the solution alone
(no multipliers, the warm options' barrier parameter) the 2.2 m/s stride's refinement took 56 iterations."""
from __future__ import annotations

import numpy as np

from ..formulation.stride import (StrideProblem, fore_aft_shape_nodes, stance_load_shape_pairs,
                                  vertical_load_shape_pairs)
from .nlp import StrideNLP
from .solution_cache import WarmStart


def _node_map(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """For each node of ``src``, its index in ``dst`` (which must contain every one of them)."""
    k = np.clip(np.searchsorted(dst, src - 1e-9), 0, dst.size - 1)
    if not np.allclose(dst[k], src, rtol=0.0, atol=1e-9):
        raise ValueError("the finer grid must contain every node of the solution's grid")
    return k


def carry_to_grid(src: StrideProblem, start: WarmStart, dst: StrideNLP) -> WarmStart:
    """``start`` (the final point of ``src``'s last stage) on ``dst``'s problem: the control points as they are,
    the lifted variables where the motion puts them (``dst.lift``), each node's multipliers at its node (the
    extra nodes' 0), the rows across nodes' by the nodes they join (a row new to the finer grid: 0)."""
    prob = dst.problem
    if prob.n_variables != src.n_variables or len(prob.groups) != len(src.groups):
        raise ValueError("the two problems must have the same variables and node groups")
    n = src.n_variables
    x = dst.lift(start.x[:n])
    lam_x = np.zeros(dst.nx)
    lam_x[:n] = start.lam_x[:n]
    lam_g = np.zeros(dst.ng_full)
    row_src = row_dst = 0
    for g, (gs, gd) in enumerate(zip(src.groups, prob.groups)):
        k = _node_map(gs.times, gd.times)
        R = gs.rows.size
        block = start.lam_g[row_src:row_src + R * gs.times.size].reshape(gs.times.size, R)
        lam_g[row_dst:row_dst + R * gd.times.size].reshape(gd.times.size, R)[k] = block
        row_src += R * gs.times.size
        row_dst += R * gd.times.size
        if gs.n_lift:
            lam_x[prob.lifted_columns(g)[k]] = start.lam_x[src.lifted_columns(g)]
    # the rows linear in x, after the node rows: continuity (the same rows), then the shape rows, each named by
    # its nodes' times and sign
    lin_src, lin_dst = start.lam_g[row_src:], lam_g[row_dst:]
    t_src, t_dst = src.groups[0].times, prob.groups[0].times

    def keys(problem: StrideProblem, t: np.ndarray) -> list[tuple]:
        out = [("vertical", round(t[a], 9), round(t[b], 9), s) for a, b, s in vertical_load_shape_pairs(problem)]
        out += [("fore_aft", round(t[k_], 9), s) for k_, _, s in fore_aft_shape_nodes(problem)]
        out += [("stance", round(t[a], 9), round(t[b], 9), s)
                for a, _, b, _, s, _ in stance_load_shape_pairs(problem)]
        return out

    ks, kd = keys(src, t_src), keys(prob, t_dst)
    nc = lin_src.size - len(ks)
    if nc != lin_dst.size - len(kd) or nc < 0:
        raise ValueError("the two problems' continuity rows differ")
    lin_dst[:nc] = lin_src[:nc]
    at = {key: i for i, key in enumerate(kd)}
    for i, key in enumerate(ks):
        if key in at:
            lin_dst[nc + at[key]] = lin_src[nc + i]
    return WarmStart(x, lam_x, lam_g)
