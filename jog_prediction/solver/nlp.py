"""The stride NLP for IPOPT with derivatives assembled by the chain rule through the spline basis.

Every node constraint g_k depends on the control points only through z_k = (q, q', q'') at the node, which is
a constant linear map of them: z_k = M_k x, and (dynamic nodes) on the node's own lifted variables w_k.
So dg_k/dx = J_k(z_k, w_k) [M_k, I] and the Hessian of the Lagrangian is assembled from the node Hessians
H_k the same way, with J_k and H_k the derivatives of ONE small SX function, evaluated for all nodes in one
mapped call on both cores. This is what design/solver-notes.md measured as the fastest exact-Hessian variant
(one graph over all 495 variables took 3x longer per solve and 48 s to set up).
M_k is sparse twice over: DOF i of z only sees DOF i's control points, and a cubic B-spline has only 4 nonzero
basis functions at any time, so each node touches 4 of the control points of each DOF.

Why w is a variable: the wrench the motion needs depends on all 55 DOFs, and through the stance foot's
wrench so did every torque row of both legs. With w, only its six defining rows are that dense; a torque row
sees its joint's chain and w. The factorisation's work goes with the sum of the rows' squared widths. For the
same reason w also holds the strength DOFs' torques (session 18): each had four rows as wide as its joint's
chain (strength upper and lower, the effort cap's two); now one (its definition), and the four read the lifted
torque and the DOF's own (q, q'). The lifted torques enter every row linearly, so the node Hessians leave them
out.

The objective is w1 f1 + w2 f2 + w3 f3: f1 (tracking) is quadratic in x with a constant Hessian; f2 (effort) is a
sum of node terms handled like the constraints; f3 (the left step's position symmetry, eq. 3.4; none for a
stride) is ||A x - b||^2, quadratic too. (w1, w2, w3) are the NLP parameters, so one solver serves every stage.
"""
from __future__ import annotations

import functools
import inspect
import sys
import weakref

import casadi as ca
import numpy as np

from ..dynamics.codegen import compile_flags, compiled_by_recipe
from ..formulation.stride import StrideProblem, linear_rows
from ..model.joints import NDOF
from ..object_cache import ObjectCache
from . import scatter
from .chunks import run_chunks

NZ = 3 * NDOF


def _sparse_dm(a: np.ndarray) -> ca.DM:
    """``a`` as a DM of its nonzeros. ca.DM of a numpy matrix keeps every entry: the linear rows (290 x 2,983 with
    846 nonzeros on the last stage's grid) took 86 ms to convert at each solver's set-up, and IPOPT's every g
    evaluation multiplied all 0.87 M. A product skips no nonzero and adds the rest in the same order, so g is the
    same to the bit."""
    cols, rows = np.nonzero(np.asarray(a, dtype=float).T)  # column by column, as a DM holds them
    sp = ca.Sparsity.triplet(a.shape[0], a.shape[1], rows.tolist(), cols.tolist())
    return ca.DM(sp, a[rows, cols])


class _NumpyFunction(ca.Callback):
    """A CasADi Function whose value is computed by a bound method of a StrideNLP on numpy arrays.

    It holds the method weakly: the NLP keeps its callbacks alive (CasADi needs them while its solvers run), and
    a strong reference back made each stage's NLP a reference cycle whose ~0.4 GB of functions and buffers
    waited for the cyclic collector (three solves in one process peaked at 1.27 GB instead of 1.04 GB)."""

    def __init__(self, name: str, in_sp: list[ca.Sparsity], out_sp: list[ca.Sparsity], fn, in_names, out_names,
                 optional_outputs: tuple[int, ...] = ()):
        ca.Callback.__init__(self)
        self._in_sp, self._out_sp, self._method = in_sp, out_sp, weakref.WeakMethod(fn)
        self._in_names, self._out_names = in_names, out_names
        # outputs that the method takes as None where the caller does not want them (it then skips them)
        self._optional = frozenset(optional_outputs)
        self.construct(name, {})

    def _fn(self, *args):
        method = self._method()
        if method is None:
            raise RuntimeError(f"{self.name()}: its StrideNLP no longer exists (keep the NLP while using its functions)")
        method(*args)

    def get_n_in(self):
        return len(self._in_sp)

    def get_n_out(self):
        return len(self._out_sp)

    def get_sparsity_in(self, i):
        return self._in_sp[i]

    def get_sparsity_out(self, i):
        return self._out_sp[i]

    def get_name_in(self, i):
        return self._in_names[i]

    def get_name_out(self, i):
        return self._out_names[i]

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        ins = [np.frombuffer(a, dtype=float) if a is not None else np.zeros(sp.nnz())
               for a, sp in zip(arg, self._in_sp)]
        # an output the caller does not want comes as None: skipped where the method can, else computed into scratch
        # space (IPOPT's CasADi interface asks for the gradient and the Jacobian alone, never f and g with them)
        outs = [np.frombuffer(r, dtype=float) if r is not None else None if i in self._optional
                else np.empty(sp.nnz()) for i, (r, sp) in enumerate(zip(res, self._out_sp))]
        self._fn(*ins, *outs)
        return 0

    def eval(self, arg):  # DM path (used by direct calls in tests)
        ins = [np.array(ca.DM(a).nonzeros()) for a in arg]
        outs = [np.zeros(sp.nnz()) for sp in self._out_sp]
        self._fn(*ins, *outs)
        return [ca.DM(sp, o) for sp, o in zip(self._out_sp, outs)]


class _LastValues:
    """A group's mapped node values for the MX f and g of IPOPT's trial points, the last inputs' outputs kept: IPOPT
    asks for f and then for g at the same point, and each called the mapped function (3.5 ms on the last stage's 83
    dynamic nodes). The second call now copies the first's outputs: the same function of the same inputs, so f and g
    are the same to the bit."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self.buffer, self.trigger = fn.buffer()
        self.inputs: list[np.ndarray] | None = None
        self.outputs: list[np.ndarray] = []

    def evaluate(self, *arrays: np.ndarray) -> None:
        n_in = self.fn.n_in()
        ins, outs = arrays[:n_in], arrays[n_in:]
        if self.inputs is None or not all(np.array_equal(a, b) for a, b in zip(ins, self.inputs)):
            for i, a in enumerate(ins):
                self.buffer.set_arg(i, memoryview(a))
            for i, o in enumerate(outs):
                self.buffer.set_res(i, memoryview(o))
            self.trigger()
            self.inputs = [a.copy() for a in ins]
            self.outputs = [o.copy() for o in outs]
        else:
            for o, v in zip(outs, self.outputs):
                o[:] = v


class _LastValuesFunction(_NumpyFunction):
    """_LastValues as a CasADi Function, whose derivatives are the mapped function's own (CasADi's IPOPT interface
    builds the Lagrangian's gradient function from f and g when it starts; the solve asks our derivatives)."""

    def __init__(self, last: _LastValues):
        fn = last.fn
        self._mapped = fn
        super().__init__(f"{fn.name()}_last", [fn.sparsity_in(i) for i in range(fn.n_in())],
                         [fn.sparsity_out(i) for i in range(fn.n_out())], last.evaluate, fn.name_in(), fn.name_out())

    def has_forward(self, nfwd):
        return True

    def get_forward(self, nfwd, name, inames, onames, opts):
        return self._mapped.forward(nfwd)

    def has_reverse(self, nadj):
        return True

    def get_reverse(self, nadj, name, inames, onames, opts):
        return self._mapped.reverse(nadj)


class _NodeFunctions:
    """The SX functions of one node of a group (value; Jacobian and effort gradient; Hessian of the Lagrangian)
    and their patterns. They depend on the group's function only, not on its time grid: the stages of a solve
    share them (building them took ~0.5 s per stage)."""

    def __init__(self, group, flags: tuple[str, ...] = ()):
        nw = group.n_lift
        z = ca.SX.sym("z", NZ)
        w = ca.SX.sym("w", nw)
        p = ca.SX.sym("p", group.params.shape[0])
        g, tau_n = group.function(z[:NDOF], z[NDOF:2 * NDOF], z[2 * NDOF:], p, w)
        if tau_n.numel() and not nw:  # hess_lag adds the effort's J'J to the dense node Hessians of lifted groups
            raise ValueError(f"node group {group.name}: an effort term needs the group's lifted variables")
        self.R = R = g.shape[0]
        self.numeric_effort = bool(tau_n.numel())
        self.n_tau, self.jt_flat, self.hess_flat = int(tau_n.numel()), None, None
        ins = [z, w, p] if nw else [z, p]
        name = group.name

        @functools.cache  # built once: a failed compile falls back to the same functions
        def derivatives() -> tuple[ca.Function, ca.Function]:
            lam = ca.SX.sym("lam", R)
            zw = ca.vertcat(z, w)
            # one Jacobian of the rows and the normalised torques together: 218 k instructions for the dynamic node
            # against 252 k for the rows' alone (CasADi picks its AD sweeps for the joint pattern)
            jac_all = ca.jacobian(ca.vertcat(g, tau_n), zw)
            jac, jt = jac_all[:R, :], jac_all[R:, :]
            jac_out = [jac, ca.densify(2.0 * ca.mtimes(jt.T, tau_n))]  # the effort's gradient
            # The effort's curvature, sig * (2 J'J + 2 sum_i tau_i Hess(tau_i)) with J the normalised torques'
            # Jacobian, is formed outside the SX Hessian, which is of lam'g + mu'tau with mu an input: 2 sig J'J in
            # hess_lag with numpy's batched matrix product (as SX it was 806 k of the dynamic node Hessian's 1.18 M
            # instructions), and the torques' own second derivatives through mu = 2 sig tau (the exact effort
            # Hessian), or mu = 0 (the Gauss-Newton one: config/solver.yaml, effort_hessian; positive semi-definite,
            # the constraints' curvature exact). The torques are rows of g already (strength_torque, torque limits),
            # so mu costs the SX Hessian ~0.04 % more instructions; the exact effort Hessian as SX (sig * effort in
            # the Lagrangian) took 1.04 M against 382 k, and its build 1.1 s against 0.6 s (session 22). With mu = 0
            # the values are the plain lam'g Hessian's to the bit, so both effort Hessians share this one function.
            mu = ca.SX.sym("mu", self.n_tau)
            hess = ca.hessian(ca.dot(lam, g) + ca.dot(mu, tau_n), zw)[0]
            if self.numeric_effort:
                jac_out += [jt, tau_n]
            return (ca.Function(f"{name}_jac", ins, jac_out), ca.Function(f"{name}_hess", ins + [lam, mu], [hess]))

        derived = None
        if flags:
            # CasADi's C code of the same expressions, compiled once per settings (every subject and load shares
            # them) and cached on disk (dynamics/codegen.py): the same values to the bit, the dynamic node's
            # Jacobian 63 -> 9 ms and its Hessian 138 -> 24 ms for 83 nodes with -O1 (which took 45 and 143 s to
            # compile; session 23). They are looked up by what derives them (the node's rows and torques, and this
            # class's code) before they are built: building and serialising them took a fresh process ~1.4 s. The
            # value function stays SX: IPOPT's CasADi interface differentiates the NLP's f and g, which call it,
            # when it builds its solver (a compiled function has no derivatives), and it is cheap (1-2 ms a grid).
            try:
                derived = compiled_by_recipe(_derivative_recipe(ins, g, tau_n), derivatives, flags)
            except (RuntimeError, OSError) as exc:  # no compiler, or it failed: the SX functions, which are exact
                print(f"jog_prediction: the node functions of {name} run uncompiled: {exc}", file=sys.stderr,
                      flush=True)
        jac_fn, hess_fn = derived or derivatives()
        self.functions = (ca.Function(f"{name}_val", ins, [g, ca.sumsqr(tau_n)]), jac_fn, hess_fn)
        self.jac_sp_node = jac_fn.sparsity_out(0)
        hess_sp = hess_fn.sparsity_out(0)
        # A group with lifted variables is assembled from dense node Hessians (see hess_lag) over z and the
        # leading lifted entries that have second derivatives (the ground wrench: the lifted torques enter every
        # row linearly and the effort not at all): the SX function's nonzeros are placed into them (column-major;
        # symmetric, so either order).
        self.hess_dense = bool(nw)
        self.nw_curved = 0
        if self.hess_dense:
            hr_, hc_ = (np.asarray(v) for v in hess_sp.get_triplet())
            if self.numeric_effort:
                jr, jc = (np.asarray(v) for v in jac_fn.sparsity_out(2).get_triplet())
            used = np.concatenate([hc_, jc]) if self.numeric_effort else hc_
            self.nw_curved = nwc = max(int(used.max()) + 1 - NZ, 0) if used.size else 0
            m = NZ + nwc
            self.hess_flat = hc_ * m + hr_
            self.hess_sp_node = ca.Sparsity.dense(m, m)
            if self.numeric_effort:
                self.jt_flat = jc * self.n_tau + jr  # positions in J' (m, n_tau), row-major
        else:
            self.hess_sp_node = hess_sp


def _derivative_recipe(ins, g, tau_n) -> str | None:
    """What the node derivative functions follow from: the node's rows and normalised torques (their serialised
    expressions) and _NodeFunctions's code, which derives them; None where that code's source is not at hand."""
    try:
        code = inspect.getsource(_NodeFunctions)
    except (OSError, TypeError):
        return None
    return ca.Function("recipe", ins, [g, tau_n]).serialize() + "|" + code


# The derivative functions of the last few group functions. They depend on the group's function alone, not on
# its time grid: the stages of a solve share them, and so do later solves of a problem whose node functions
# came from the same layout (formulation/stride.py keeps those): every subject and load shares them.
# Building them took ~0.5 s per group function.
# Two settings' dynamic and kinematic groups: every subject and load shares the node functions
# (formulation/stride.py), and both effort Hessians use the same functions (see _NodeFunctions)
_BUILT: ObjectCache[_NodeFunctions] = ObjectCache(kept=4)


def _node_functions_of(group, flags: tuple[str, ...] = ()) -> _NodeFunctions:
    return _BUILT.get(group.function, lambda: _NodeFunctions(group, flags), tuple(flags))


def node_compile_flags(problem: StrideProblem) -> tuple[str, ...]:
    """The compiler flags of ``problem``'s node functions (config/solver.yaml compile_node_functions, or
    $JOG_PREDICTION_COMPILE); () for the SX virtual machine."""
    return compile_flags(problem.settings.compile_node_functions)


def prepare_derivatives(problem: StrideProblem) -> None:
    """Build (and keep) the derivative functions of ``problem``'s node functions, for every time grid (and compile
    them where they are compiled and not on disk yet), and the assembly's kernels (solver/scatter.py)."""
    flags = node_compile_flags(problem)
    for grp in problem.groups:
        _node_functions_of(grp, flags)
    scatter.compiled()


class _Group:
    """One node group's mapped SX functions and the index maps that place its derivatives in the NLP's.

    A node's inputs are z = (q, q', q'') (a linear map of the control points) and, for the dynamic group, its
    own lifted variables w (the ground wrench and the strength DOFs' torques, ``nw`` per node, columns
    ``col_offset + nw k ...`` of x).
    """

    def __init__(self, group, basis, n: int, row_offset: int, col_offset: int, threads: int,
                 gauss_newton_effort: bool = False, flags: tuple[str, ...] = ()):
        self.group = group
        self.N = N = len(group.times)
        self.params = group.params
        self.effort_weights = group.effort_weights
        B = np.stack(basis.matrices(group.times), axis=0)  # (3, N, n)
        self.B = B
        # Each node sees 4 consecutive control points (its knot span's); at a knot one of the 4 has a zero
        # basis value, kept as a structural entry so every node has the same shape.
        nz_cols = [np.flatnonzero(np.any(np.abs(B[:, k, :]) > 0.0, axis=0)) for k in range(N)]
        first = np.array([min(int(c[0]), n - 4) for c in nz_cols])
        for k, c in enumerate(nz_cols):
            assert first[k] <= c[0] and c[-1] < first[k] + 4, "a node's basis spans more than 4 control points"
        self.first = first
        # the nodes grouped by their first control point (the knot span): node blocks are summed per span
        self.span_order = np.argsort(first, kind="stable")
        self.span_first, self.span_starts = np.unique(first[self.span_order], return_index=True)
        self.span_nodes = np.split(self.span_order, self.span_starts[1:])  # the node indices of each span
        self.Bsup = np.stack([B[:, k, first[k]:first[k] + 4] for k in range(N)], axis=1)  # (3, N, 4)
        # per span, hess_lag's map from its nodes' Hessians (node, derivative d, derivative e) to the span's block
        # (control point j, control point l): K[(j, l), (k, d, e)] = B[d, k, j] B[e, k, l]; and the span's nodes
        # as a slice where they are consecutive (the node Hessians are then read in place)
        self.span_kron = [np.ascontiguousarray(np.einsum("dkj,ekl->jlkde", self.Bsup[:, ks], self.Bsup[:, ks])
                                               .reshape(16, 9 * ks.size)) for ks in self.span_nodes]
        self.span_index = [slice(int(ks[0]), int(ks[-1]) + 1) if np.array_equal(ks, np.arange(ks[0], ks[-1] + 1))
                           else ks for ks in self.span_nodes]

        self.nw = nw = group.n_lift
        self.col_offset = col_offset
        built = _node_functions_of(group, flags)
        self.R = R = built.R
        self.numeric_effort, self.n_tau, self.jt_flat = built.numeric_effort, built.n_tau, built.jt_flat
        self.jt_src = None if self.jt_flat is None else np.arange(np.asarray(self.jt_flat).size)
        self.gauss_newton_effort = bool(gauss_newton_effort)
        self.hess_dense, self.hess_flat, self.nw_curved = built.hess_dense, built.hess_flat, built.nw_curved
        if self.hess_dense:
            # Where hess_lag puts each nonzero of a dense node Hessian (rows and columns: z = (q, q', q'') = d * 55 + i,
            # then the curved lifted entries): a (z, z) entry into the node's (d, e, i, b) array, which the span
            # contraction reads as 9 rows of (i, b) per node; an entry in a lifted column into the node's (row,
            # lifted column) array. The matrix is symmetric and given whole: the (lifted, z) entries are the same.
            m = NZ + self.nw_curved
            hr, hc = self.hess_flat % m, self.hess_flat // m
            zz = (hr < NZ) & (hc < NZ)
            self.hz_src = np.flatnonzero(zz)
            self.hz_flat = (((hr[zz] // NDOF) * 3 + hc[zz] // NDOF) * NDOF + hr[zz] % NDOF) * NDOF + hc[zz] % NDOF
            self.hw_src = np.flatnonzero(hc >= NZ)
            self.hw_flat = hr[hc >= NZ] * self.nw_curved + (hc[hc >= NZ] - NZ)
        self.jac_sp_node, self.hess_sp_node = built.jac_sp_node, built.hess_sp_node
        self.node_functions = built.functions
        self.f_val, self.f_jac, self.f_hess = (f.map(N, "thread", threads) for f in self.node_functions)
        self.row_offset = row_offset
        self.lift_layout = group.lift_layout()

        # structural pattern: rows of node k see the DOF columns of the node Jacobian (any of q, q', q'')
        jac_dense = np.array(ca.DM(self.jac_sp_node, 1.0).full()) != 0.0  # (R, 165 + nw)
        self.dof_pattern = jac_dense[:, :NZ].reshape(R, 3, NDOF).any(axis=1)  # (R, 55)
        rr, ii = np.nonzero(self.dof_pattern)
        self.rows = (row_offset + np.arange(N)[:, None, None] * R + np.zeros((1, 4, 1), dtype=int) + rr[None, None, :])
        self.cols = (ii[None, None, :] * n + first[:, None, None] + np.arange(4)[None, :, None])
        self.L = len(rr)
        er, ec = (np.asarray(v) for v in self.jac_sp_node.get_triplet())
        zpart = ec < NZ
        self.jz_idx = np.flatnonzero(zpart)
        self.je_d, je_i = ec[zpart] // NDOF, ec[zpart] % NDOF
        lidx = -np.ones((R, NDOF), dtype=int)
        lidx[rr, ii] = np.arange(len(rr))
        self.je_l = lidx[er[zpart], je_i]  # pattern index of each z-part node-Jacobian nonzero
        # CasADi stores the node Jacobian column by column, so its z part is a leading block of the nonzeros
        assert np.array_equal(self.jz_idx, np.arange(self.jz_idx.size))
        self.jz_n = int(self.jz_idx.size)
        # the basis value each (node, z nonzero, control point) product carries: constant on the grid
        self.jz_basis = np.ascontiguousarray(self.Bsup[self.je_d].transpose(1, 0, 2))  # (N, nnz_z, 4)
        # the w part: each nonzero of a node's Jacobian is one entry of the NLP's
        self.wrows = row_offset + np.arange(N)[:, None] * R + er[~zpart][None, :]  # (N, nnz_w)
        self.wcols = col_offset + np.arange(N)[:, None] * nw + (ec[~zpart] - NZ)[None, :]

        hd = np.array(ca.DM(self.hess_sp_node, 1.0).full()) != 0.0
        self.dof_pairs = hd[:NZ, :NZ].reshape(3, NDOF, 3, NDOF).any(axis=(0, 2))  # (55, 55)

    def inputs(self, Z: np.ndarray, x: np.ndarray) -> list[np.ndarray]:
        """The mapped functions' leading inputs: node states and, if lifted, this group's w (nw, N)."""
        if not self.nw:
            return [Z, self.params]
        Wk = np.asarray(x[self.col_offset:self.col_offset + self.N * self.nw]).reshape(self.N, self.nw).T
        return [Z, Wk, self.params]


class StrideNLP:
    """f, g and their derivatives for one StrideProblem.

    Variables x = (control points, each DOF's contiguous: n_ctrl x 55; then the dynamic nodes' lifted w: the
    ground wrench in body weights, then the strength DOFs' torques in units of their effort, formulation/stride.py
    LIFT_BLOCKS). ``lift`` makes the second part from the first.

    ``rows`` (indices into the full constraint vector: every group's node rows, then the continuity rows)
    selects the rows IPOPT sees. A stage passes the rows it bounds: a row with no bounds constrains nothing,
    but it would still be a row of every KKT factorisation (the free torque rows of the first stages were
    half of the linear algebra's work). The node functions still compute every row; only the selection
    travels.
    """

    def __init__(self, problem: StrideProblem, threads: int = 2, rows: np.ndarray | None = None):
        selected = rows
        self.problem = problem
        self.threads = int(threads)
        n = problem.basis.n_ctrl
        self.n = n
        self.n_ctrl_vars = n * NDOF
        self.groups: list[_Group] = []
        offset = 0
        col = self.n_ctrl_vars
        for grp in problem.groups:
            gr = _Group(grp, problem.basis, n, offset, col, threads,
                        gauss_newton_effort=problem.settings.effort_hessian == "gauss_newton",
                        flags=node_compile_flags(problem))
            self.groups.append(gr)
            offset += gr.R * gr.N
            col += gr.N * gr.nw
        self.n_node_rows = offset
        self.nx = col

        # constant pieces: tracking objective f1 = sum_i e_i' W_i e_i, e_i = Bt P_i - ref_i (quadratic in x)
        Bt = problem.basis.matrices(problem.tracking_times)[0]
        Wt = problem.tracking_weight_matrices()  # (55, N, N)
        ref = problem.tracking_reference  # (N, 55)
        self.track_H = 2.0 * np.einsum("kn,ikl,lm->inm", Bt, Wt, Bt, optimize=True)  # (55, n, n)
        self.track_lin = 2.0 * np.einsum("kn,ikl,li->ni", Bt, Wt, ref, optimize=True)  # (n, 55)
        self.track_const = float(np.einsum("ki,ikl,li->", ref, Wt, ref, optimize=True))
        self.track_mask = problem.tracking_dof_weights
        # f3 = ||A x - b||^2 on the control points (the left step of the one-step formulation), else none
        sym = problem.symmetry_objective()
        self.sym_A, self.sym_b = (None, None) if sym is None else (np.asarray(sym[0], dtype=float),
                                                                   np.asarray(sym[1], dtype=float))

        # rows linear in x: continuity (control points), vertical load shape (w)
        assert problem.n_lifted_variables == self.nx
        self.Gc, self.lbc, self.ubc = linear_rows(problem)
        self.nc = self.Gc.shape[0]
        self.ng_full = self.n_node_rows + self.nc

        # Jacobian sparsity: every group's (node, control point, pattern entry) triplets and its w entries,
        # then continuity
        crr, ccc = np.nonzero(self.Gc)
        rows, cols = [], []
        for gr in self.groups:
            rows += [gr.rows.reshape(-1), gr.wrows.reshape(-1)]
            cols += [gr.cols.reshape(-1), gr.wcols.reshape(-1)]
        rows.append(self.n_node_rows + crr)
        cols.append(ccc)
        jac_sp_full, jmap = ca.Sparsity.triplet(self.ng_full, self.nx, np.concatenate(rows).tolist(),
                                                np.concatenate(cols).tolist(), True)
        jmap = np.asarray(jmap)
        start = 0
        for gr in self.groups:
            size = gr.N * 4 * gr.L
            gmap = jmap[start:start + size].reshape(gr.N, 4, gr.L)
            # scatter target of node-Jacobian nonzero e of node k times basis jj: (N, nnz_e, 4)
            gr.jtarget_full = gmap[:, :, gr.je_l].transpose(0, 2, 1).reshape(-1)
            start += size
            size = gr.wrows.size
            gr.wtarget_full = jmap[start:start + size]  # (N * nnz_w,), node-major like the node Jacobians
            start += size
        self._jc_target_full = jmap[start:]
        self._jc_vals_full = self.Gc[crr, ccc]
        self._jnnz_full = jac_sp_full.nnz()
        self._jac_sp_full = jac_sp_full
        self.select_rows(selected)

        # Hessian sparsity (upper triangle): coupled DOF pairs at control points sharing a node support,
        # the tracking blocks (dense within each DOF), and each lifted node's (control points, w) and (w, w)
        nP = self.n_ctrl_vars
        Hpat = np.zeros((NDOF, n, NDOF, n), dtype=bool)
        for gr in self.groups:
            for f0 in np.unique(gr.first):
                Hpat[:, f0:f0 + 4, :, f0:f0 + 4] |= gr.dof_pairs[:, None, :, None]
        # The tracking term's own entries, as they are: banded per DOF (a control point's B-spline overlaps those of
        # the 3 on each side), dense only for a DOF tracked about its mean (its error's mean couples the whole
        # stride). Declared dense for every DOF, as until session 26, each DOF's control points were one clique: the
        # whole motion coupled in the KKT system's pattern, MUMPS's largest front 796 rows and 6.3e8 operations a
        # factorisation of the load re-plan's last stage, banded 509 and 4.7e8 (docs/formulation.md, "Speed
        # (session 26)").
        Hpat[np.arange(NDOF), :, np.arange(NDOF), :] |= (self.track_H != 0.0) | np.eye(n, dtype=bool)[None]
        Hfull = np.zeros((self.nx, self.nx), dtype=bool)
        Hfull[:nP, :nP] = Hpat.reshape(nP, nP)
        sym_H = None
        if self.sym_A is not None:  # f3's constant Hessian 2 A'A couples each DOF's end control points with its mirror's
            sym_H = 2.0 * self.sym_A.T @ self.sym_A
            Hfull[:nP, :nP] |= sym_H != 0.0
        for gr in self.groups:
            if not gr.nw:
                continue
            # only the lifted entries with second derivatives (the ground wrench) have Hessian entries
            nwc = gr.nw_curved
            cp = (np.arange(NDOF)[None, :, None] * n + gr.first[:, None, None] + np.arange(4)[None, None, :])
            wc = gr.col_offset + np.arange(gr.N)[:, None] * gr.nw + np.arange(nwc)[None, :]  # (N, nwc)
            gr.zw_rows = np.broadcast_to(cp[:, :, :, None], (gr.N, NDOF, 4, nwc))
            gr.zw_cols = np.broadcast_to(wc[:, None, None, :], (gr.N, NDOF, 4, nwc))
            Hfull[gr.zw_rows.reshape(-1), gr.zw_cols.reshape(-1)] = True
            a, b = np.triu_indices(nwc)
            gr.ww_ab = (a, b)
            gr.ww_rows, gr.ww_cols = wc[:, a], wc[:, b]
            Hfull[gr.ww_rows.reshape(-1), gr.ww_cols.reshape(-1)] = True
        hr, hc = np.nonzero(np.triu(Hfull | Hfull.T))
        self.hess_sp = ca.Sparsity.triplet(self.nx, self.nx, hr.tolist(), hc.tolist())
        hr, hc = self.hess_sp.get_triplet()
        self._hr, self._hc = np.asarray(hr), np.asarray(hc)
        lookup = -np.ones((self.nx, self.nx), dtype=np.int64)
        lookup[self._hr, self._hc] = np.arange(len(self._hr))
        pp = (self._hr < nP) & (self._hc < nP)
        self._hpp_idx = np.flatnonzero(pp)
        self._hpp_flat = self._hr[pp] * nP + self._hc[pp]
        for gr in self.groups:
            if gr.nw:
                gr.zw_target = lookup[gr.zw_rows, gr.zw_cols]  # (N, 55, 4, nw): cp rows < w columns
                gr.ww_target = lookup[gr.ww_rows, gr.ww_cols]
                assert np.all(gr.zw_target >= 0) and np.all(gr.ww_target >= 0)
            if gr.hess_dense:
                continue  # a dense node Hessian is contracted with einsum instead (cheaper than scattering)
            ha, hb = (np.asarray(v) for v in gr.hess_sp_node.get_triplet())
            da, ia, db, ib = ha // NDOF, ha % NDOF, hb // NDOF, hb % NDOF
            f = gr.first[:, None, None, None]
            rows_g = ia[None, :, None, None] * n + f + np.arange(4)[None, None, :, None]
            cols_g = ib[None, :, None, None] * n + f + np.arange(4)[None, None, None, :]
            tgt = np.where(rows_g <= cols_g, lookup[rows_g, cols_g], -1)  # below the diagonal: mirrored
            assert not np.any((rows_g <= cols_g) & (tgt < 0)), "Hessian entry outside the declared pattern"
            tgt = tgt.reshape(-1)
            keep = tgt >= 0
            gr.htarget = tgt[keep]
            # the node Hessian entry and the basis product of each kept (node, entry, j, l) term: constant
            Ba = gr.Bsup[da].transpose(1, 0, 2)  # (N, nnz_h, 4)
            Bb = gr.Bsup[db].transpose(1, 0, 2)
            gr.hweight = (Ba[:, :, :, None] * Bb[:, :, None, :]).reshape(-1)[keep]
            gr.hsource = np.broadcast_to(np.arange(gr.N * len(ha)).reshape(gr.N, len(ha), 1, 1),
                                         (gr.N, len(ha), 4, 4)).reshape(-1)[keep]
        ti, tj, tl = np.meshgrid(np.flatnonzero(self.track_mask), np.arange(n), np.arange(n), indexing="ij")
        keep = (tj <= tl) & (self.track_H[ti, tj, tl] != 0.0)  # the declared entries (above)
        self._ttarget = lookup[ti[keep] * n + tj[keep], ti[keep] * n + tl[keep]]
        self._tvals = self.track_H[ti[keep], tj[keep], tl[keep]]
        assert np.all(self._ttarget >= 0)
        self._starget, self._svals = np.zeros(0, dtype=np.int64), np.zeros(0)
        if sym_H is not None:
            sr, sc = np.nonzero(np.triu(sym_H))
            self._starget, self._svals = lookup[sr, sc], sym_H[sr, sc]
            assert np.all(self._starget >= 0)
        self._buffers = {}
        self._cb: dict[bool, list] = {}
        # id(group) -> [x, the value function's outputs or None until asked for, the Jacobian function's outputs]
        self._derivative_cache: dict[int, list] = {}

    def select_rows(self, rows: np.ndarray | None) -> None:
        """Serve the rows ``rows`` (None: every row) from now on: what depends on them (the Jacobian's pattern, the
        groups with a selected row, the lifted blocks their rows define). The kinematic and ground stages share a
        grid and differ in their rows; building the ground stage's NLP anew took 0.43 s (solver/ipopt.py)."""
        kept = np.arange(self.ng_full) if rows is None else np.asarray(rows, dtype=np.int64)
        if kept.size and (np.any(np.diff(kept) <= 0) or kept[0] < 0 or kept[-1] >= self.ng_full):
            raise ValueError("rows must be increasing indices into the constraint vector")
        self.kept = kept
        self.ng = int(kept.size)
        self.all_rows = rows is None
        self.jac_sp, jsel = self._jac_sp_full.sub(kept.tolist(), list(range(self.nx)))
        # The scatter targets in the selected Jacobian's nonzeros, -1 for an entry of a row left out: the Jacobian
        # is assembled into IPOPT's buffer directly (a gather of the selected entries from the full one took ~1 ms a
        # call), each selected entry the same sum in the same order as before.
        position = np.full(self._jnnz_full, -1, dtype=np.int64)
        position[np.asarray(jsel, dtype=np.int64)] = np.arange(len(jsel))
        jc_target = position[self._jc_target_full]
        self._jc_target, self._jc_vals = jc_target[jc_target >= 0], self._jc_vals_full[jc_target >= 0]
        for gr in self.groups:
            gr.jtarget = position[gr.jtarget_full]
            wtarget = position[gr.wtarget_full]
            kept_w = wtarget >= 0
            gr.wtarget, gr.wsource = wtarget[kept_w], None if kept_w.all() else np.flatnonzero(kept_w)
            # a group none of whose rows are selected needs no Jacobian
            gr.any_kept = bool(np.any((kept >= gr.row_offset) & (kept < gr.row_offset + gr.R * gr.N)))
            # without its defining rows a lifted block means nothing: the solver holds it fixed
            gr.lift_free = np.ones(gr.nw, dtype=bool)
            for _, rows_k, cols_k in gr.lift_layout:
                gr.lift_free[cols_k] = bool(np.all(np.isin(
                    gr.row_offset + np.arange(gr.N)[:, None] * gr.R + np.arange(gr.R)[rows_k][None, :], kept)))

    def rebind(self, problem: StrideProblem) -> None:
        """Serve ``problem`` from now on: one that differs from this NLP's only in its loads or its subject's body
        mass and strength, which the node functions take as parameters (the same functions, time grids, rows,
        objective and bounds), or in how IPOPT runs (its options, the effort Hessian), so the index
        maps and patterns built above hold for it. ~0.8 s of a load re-plan's set-up (solver/ipopt.py)."""
        old = self.problem
        if (len(problem.groups) != len(old.groups) or problem.boundary is not None or old.boundary is not None
                or any(a.function is not b.function or not np.array_equal(a.times, b.times)
                       or a.params.shape != b.params.shape for a, b in zip(problem.groups, old.groups))):
            raise ValueError("rebind: the problem has another structure (node functions, time grids or a step)")
        self.problem = problem
        for gr, grp in zip(self.groups, problem.groups):
            gr.group, gr.params = grp, grp.params
            gr.gauss_newton_effort = problem.settings.effort_hessian == "gauss_newton"
        self._derivative_cache.clear()

    # ---- helpers --------------------------------------------------------------------------------------
    def control_points(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float)[:self.n_ctrl_vars].reshape(NDOF, self.n).T  # (n, 55)

    def node_states(self, x: np.ndarray, gr: _Group) -> np.ndarray:
        P = self.control_points(x)
        Z = np.einsum("dkj,ji->dik", gr.B, P, optimize=True)  # (3, 55, N)
        return Z.reshape(NZ, gr.N)

    def lift(self, x_ctrl: np.ndarray) -> np.ndarray:
        """The full variable vector for control points ``x_ctrl``: each lifted w set to what the motion needs
        (so the ground_wrench and strength_torque rows hold exactly)."""
        x = np.concatenate([np.asarray(x_ctrl, dtype=float).ravel()[:self.n_ctrl_vars],
                            np.zeros(self.nx - self.n_ctrl_vars)])
        for gr in self.groups:
            if not gr.nw:
                continue
            Z = self.node_states(x, gr)
            wk = x[gr.col_offset:gr.col_offset + gr.N * gr.nw].reshape(gr.N, gr.nw)  # a view into x
            # block by block: a defining row is value / scale - w with its block's w at 0, and the value may
            # read the blocks before it (the torques read the ground wrench)
            for _, rows_k, cols_k in gr.lift_layout:
                G, _ = self._call(gr.f_val, *gr.inputs(Z, x))
                wk[:, cols_k] = G.reshape(gr.N, gr.R)[:, rows_k]
        return x

    def variable_bounds(self, lbx_ctrl: np.ndarray, ubx_ctrl: np.ndarray, x: np.ndarray):
        """Bounds of x: the control points' (joint limits), the lifted w free, or held at ``x``'s values in a
        stage that does not bound the rows defining them."""
        lb = np.concatenate([lbx_ctrl, np.full(self.nx - self.n_ctrl_vars, -np.inf)])
        ub = np.concatenate([ubx_ctrl, np.full(self.nx - self.n_ctrl_vars, np.inf)])
        for gr in self.groups:
            if gr.nw and not np.all(gr.lift_free):
                cols = gr.col_offset + (np.arange(gr.N)[:, None] * gr.nw + np.flatnonzero(~gr.lift_free)[None, :])
                lb[cols] = ub[cols] = x[cols]
        return lb, ub

    def _call(self, f: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
        """Evaluate a mapped node function through CasADi's zero-copy buffers (DM conversions of the
        Jacobian and Hessian took longer than computing them)."""
        key = id(f)
        if key not in self._buffers:
            self._buffers[key] = f.buffer()
        buf, trigger = self._buffers[key]
        ins = [np.ascontiguousarray(np.asarray(a, dtype=float).ravel(order="F")) for a in args]
        outs = [np.empty(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(ins):
            buf.set_arg(i, memoryview(a))
        for i, o in enumerate(outs):
            buf.set_res(i, memoryview(o))
        trigger()
        return outs

    def _tracking(self, P: np.ndarray) -> tuple[float, np.ndarray]:
        HP = np.einsum("inm,mi->ni", self.track_H, P)  # (n, 55)
        f1 = 0.5 * float(np.sum(P * HP)) - float(np.sum(P * self.track_lin)) + self.track_const
        grad = HP - self.track_lin
        return f1, np.concatenate([grad.T.reshape(-1), np.zeros(self.nx - self.n_ctrl_vars)])

    @staticmethod
    def _chain_vec(V: np.ndarray, gr: _Group) -> np.ndarray:
        """sum_k M_k^T v_k for node vectors V (165, N) -> gradient in the control points."""
        G = np.einsum("dik,dkj->ij", V.reshape(3, NDOF, gr.N), gr.B, optimize=True)  # (55, n)
        return G.reshape(-1)

    # ---- the functions IPOPT calls --------------------------------------------------------------------
    def _full(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float).ravel()
        return self.lift(x) if x.size == self.n_ctrl_vars and self.nx > x.size else x

    def objective_terms(self, x: np.ndarray) -> tuple[float, float]:
        """(f1, f2) at x: the full variable vector, or control points alone (their w lifted, see ``lift``)."""
        x = self._full(x)
        f2 = 0.0
        for gr in self.groups:
            _, eff = self._call(gr.f_val, *gr.inputs(self.node_states(x, gr), x))
            f2 += float(eff @ gr.effort_weights)
        f1, _ = self._tracking(self.control_points(x))
        return f1, f2

    def symmetry_term(self, x: np.ndarray) -> float | None:
        """f3 at x (eq. 3.4), or None when the problem has no symmetry objective."""
        if self.sym_A is None:
            return None
        r = self.sym_A @ np.asarray(x, dtype=float).ravel()[:self.n_ctrl_vars] - self.sym_b
        return float(r @ r)

    def g_value(self, x) -> np.ndarray:
        x = self._full(x)
        parts = [self._call(gr.f_val, *gr.inputs(self.node_states(x, gr), x))[0] for gr in self.groups]
        return self._select(np.concatenate(parts + [self.Gc @ x]))

    def _select(self, g_full: np.ndarray) -> np.ndarray:
        return g_full if self.all_rows else g_full[self.kept]

    def full_multipliers(self, lam_g: np.ndarray) -> np.ndarray:
        """Multipliers of the selected rows placed in the full constraint vector (0 elsewhere)."""
        if self.all_rows:
            return np.asarray(lam_g, dtype=float).ravel()
        out = np.zeros(self.ng_full)
        out[self.kept] = np.asarray(lam_g, dtype=float).ravel()
        return out

    def _node_derivatives(self, gr: _Group, x: np.ndarray, values: bool = True) -> tuple[np.ndarray | None, ...]:
        """(g, effort, node Jacobians, effort gradients[, torque Jacobians, normalised torques]) of a group's nodes
        at x. IPOPT asks
        for the objective gradient, the constraint Jacobian and then the Hessian at the same point; all three
        use this one mapped Jacobian call (the objective gradient made its own before: 32 ms of its 34).
        ``values`` False: g and the effort (the value function's outputs) may come as None; IPOPT takes f and g
        from the MX graph (``expressions``), not from the derivative functions, so they are computed on demand."""
        cached = self._derivative_cache.get(id(gr))
        if cached is None or not np.array_equal(cached[0], x):
            args = gr.inputs(self.node_states(x, gr), x)
            cached = [np.array(x, dtype=float, copy=True), None, tuple(self._call(gr.f_jac, *args))]
            self._derivative_cache[id(gr)] = cached
        if values and cached[1] is None:
            cached[1] = tuple(self._call(gr.f_val, *gr.inputs(self.node_states(x, gr), x)))
        return (*(cached[1] or (None, None)), *cached[2])

    def grad_f(self, x, p, out_f, out_grad):
        w1, w2 = float(p[0]), float(p[1])
        w3 = float(p[2]) if len(p) > 2 else 0.0
        f1, g1 = self._tracking(self.control_points(x))
        f, grad = w1 * f1, w1 * g1
        if w3 != 0.0 and self.sym_A is not None:
            r = self.sym_A @ np.asarray(x, dtype=float)[:self.n_ctrl_vars] - self.sym_b
            f += w3 * float(r @ r)
            grad[:self.n_ctrl_vars] += w3 * 2.0 * (self.sym_A.T @ r)
        if w2 != 0.0:
            for gr in self.groups:
                if not np.any(gr.effort_weights):
                    continue
                _, eff, _, geff = self._node_derivatives(gr, x, values=out_f is not None)[:4]
                if out_f is not None:
                    f += w2 * float(eff @ gr.effort_weights)
                geff = geff.reshape(gr.N, NZ + gr.nw) * gr.effort_weights[:, None]
                grad[:self.n_ctrl_vars] += w2 * self._chain_vec(geff[:, :NZ].T, gr)
                grad[gr.col_offset:gr.col_offset + gr.N * gr.nw] += w2 * geff[:, NZ:].reshape(-1)
        if out_f is not None:
            out_f[:] = f
        out_grad[:] = grad

    def jac_g(self, x, p, out_g, out_jac):
        nz = out_jac  # the selected rows' entries (select_rows)
        nz[:] = 0.0
        for gr in self.groups:
            if not gr.any_kept:
                continue
            J = self._node_derivatives(gr, x, values=False)[2].reshape(gr.N, -1)
            # each (node, z nonzero, control point) product J * basis onto its NLP entry; the groups' rows differ,
            # so no other group's sum has touched these entries (scatter.bincount_rows's condition)
            scatter.bincount_rows(nz, gr.jtarget, J, gr.jz_basis)
            if gr.nw:
                w_part = J[:, gr.jz_n:].reshape(-1)
                nz[gr.wtarget] += w_part if gr.wsource is None else w_part[gr.wsource]  # one entry per node entry
        nz[self._jc_target] += self._jc_vals
        if out_g is not None:  # IPOPT never asks (its g comes from the MX graph); a direct caller may
            out_g[:] = self.g_value(x)

    def hess_lag(self, x, p, lam_f, lam_g, out_h):
        w1, w2 = float(p[0]), float(p[1])
        w3 = float(p[2]) if len(p) > 2 else 0.0
        sf = float(lam_f[0])
        Hx = None
        lam_g = self.full_multipliers(lam_g)
        nz = np.zeros(self.hess_sp.nnz())
        for gr in self.groups:
            lam = lam_g[gr.row_offset: gr.row_offset + gr.R * gr.N]  # node-major = (R, N) column-major
            sig = sf * w2 * gr.effort_weights
            if not (np.any(lam) or np.any(sig)):
                continue  # e.g. the dynamic rows in the kinematic stage: nothing of theirs in the Lagrangian
            if gr.gauss_newton_effort or not np.any(sig):
                curvature = np.zeros((gr.n_tau, gr.N))
            else:  # the torques' second derivatives, weighed by d(sig tau'tau)/d tau (see _NodeFunctions)
                tau_n = self._node_derivatives(gr, x)[5].reshape(gr.N, gr.n_tau)
                curvature = (2.0 * sig[:, None] * tau_n).T
            (H,) = self._call(gr.f_hess, *gr.inputs(self.node_states(x, gr), x), lam.reshape(gr.N, gr.R).T,
                              curvature)
            if gr.hess_dense:
                N, nwc = gr.N, gr.nw_curved
                m = NZ + nwc
                # the node Hessians as (node, d, e, i, b): the (q, q', q'') derivative pair (d, e) and the DOF pair
                # (i, b); the lifted columns as (node, row, lifted column)
                Hk = H.reshape(N, -1)
                Hz, Hw = np.empty((N, 9 * NDOF * NDOF)), np.empty((N, m * nwc))
                jt = None
                if gr.numeric_effort and np.any(sig):  # 2 sig J'J, either effort Hessian, made in that layout
                    nt = gr.n_tau
                    jt = self._node_derivatives(gr, x)[4].reshape(N, -1)
                    JtT, Js = np.zeros((N, m * nt)), np.empty((N, m, nt))
                    scale = 2.0 * sig

                def node_blocks(a: int, b: int) -> None:  # nodes a..b-1: their rows of Hz and Hw
                    if jt is None:
                        Hz[a:b], Hw[a:b] = 0.0, 0.0
                    else:
                        scatter.rows_scatter(JtT[a:b], gr.jt_flat, jt[a:b], gr.jt_src, add=False)
                        Jt = JtT[a:b].reshape(b - a, m, nt)
                        np.multiply(Jt, scale[a:b, None, None], out=Js[a:b])
                        np.matmul(Js[a:b, :NZ].reshape(b - a, 3, 1, NDOF, nt),
                                  Jt[:, :NZ].reshape(b - a, 3, NDOF, nt)[:, None].transpose(0, 1, 2, 4, 3),
                                  out=Hz[a:b].reshape(b - a, 3, 3, NDOF, NDOF))
                        np.matmul(Js[a:b], Jt[:, NZ:].transpose(0, 2, 1), out=Hw[a:b].reshape(b - a, m, nwc))
                    scatter.rows_scatter(Hz[a:b], gr.hz_flat, Hk[a:b], gr.hz_src)
                    scatter.rows_scatter(Hw[a:b], gr.hw_flat, Hk[a:b], gr.hw_src)

                run_chunks(node_blocks, N, self.threads)
                # sum over a span's nodes k of M_k' H_k M_k, one matrix product per span (the nodes of a span share
                # their 4 control points): blk[(j, l), (i, b)] = sum over (k, d, e) of B[d, k, j] B[e, k, l]
                # H[k, d, e, i, b]. Two products and a transposed copy of the node Hessians per span took ~20 of
                # hess_lag's ~60 ms on the last stage's grid; with this hess_lag took ~43 ms (session 27). The
                # spans' products run on both cores; their sums into Hx (neighbouring spans share 3 control
                # points) in span order, as one loop did them.
                if Hx is None:
                    Hx = np.zeros((NDOF, self.n, NDOF, self.n))
                spans = list(zip(gr.span_first, gr.span_index, gr.span_kron))
                blks: list[np.ndarray | None] = [None] * len(spans)

                def span_blocks(a: int, b: int) -> None:
                    for s in range(a, b):
                        _, ks, K = spans[s]
                        blks[s] = K @ Hz[ks].reshape(-1, NDOF * NDOF)  # (16 (j, l), 55 i * 55 b)

                run_chunks(span_blocks, len(spans), self.threads)

                def span_sums(a: int, b: int) -> None:  # DOFs a..b-1 (Hx's first axis), every span in order
                    for (f0, _, _), blk in zip(spans, blks):
                        part = blk.reshape(4, 4, NDOF, NDOF)[:, :, a:b]
                        Hx[a:b, f0:f0 + 4, :, f0:f0 + 4] += part.transpose(2, 0, 3, 1)

                run_chunks(span_sums, NDOF, self.threads)
                if nwc:
                    Hw = Hw.reshape(N, m, nwc)
                    zw = np.einsum("kdiw,dkj->kijw", Hw[:, :NZ].reshape(N, 3, NDOF, nwc), gr.Bsup,
                                   optimize=True)  # (N, 55, 4, nw)
                    nz += np.bincount(gr.zw_target.reshape(-1), weights=zw.reshape(-1), minlength=nz.size)
                    a, b = gr.ww_ab
                    nz[gr.ww_target.reshape(-1)] += Hw[:, NZ:][:, a, b].reshape(-1)
            else:
                # the control points' entries of the one sparse group (the kinematic nodes'): the dense group's wait
                # in Hx and its lifted columns' (zw, ww) are others, so none is touched yet (bincount_gather's
                # condition for numpy's sums to the bit)
                scatter.bincount_gather(nz, gr.htarget, H, gr.hsource, gr.hweight)
        if Hx is not None:
            scatter.rows_scatter(nz[None, :], self._hpp_idx, Hx.reshape(1, -1), self._hpp_flat)
        if w1 != 0.0:
            nz[self._ttarget] += sf * w1 * self._tvals
        if w3 != 0.0:
            nz[self._starget] += sf * w3 * self._svals
        out_h[:] = nz

    # ---- CasADi wrappers --------------------------------------------------------------------------------
    def casadi_functions(self, free_variable: bool = False):
        """grad_f, jac_g and hess_lag as CasADi Functions for IPOPT. ``free_variable``: of x with one more entry,
        last, that nothing depends on (solver/ipopt.py _with_free_variable says why): the gradient's entry an
        explicit 0, the Jacobian's and Hessian's an empty column (their nonzeros the same). Callbacks of their own
        rather than MX wrappers around these: through a wrapper IPOPT's CasADi interface asked the callbacks for
        f and g as well, which it never wants (the gradient and the Jacobian come alone)."""
        nx = self.nx + (1 if free_variable else 0)
        sx = ca.Sparsity.dense(nx)
        sp = ca.Sparsity.dense(3)
        s1 = ca.Sparsity.dense(1)
        sg = ca.Sparsity.dense(self.ng)
        jac_sp, hess_sp = self.jac_sp, self.hess_sp
        grad_f, jac_g, hess_lag, suffix = self.grad_f, self.jac_g, self.hess_lag, ""
        if free_variable:
            jac_sp, hess_sp = ca.horzcat(jac_sp, ca.Sparsity(self.ng, 1)), ca.diagcat(hess_sp, ca.Sparsity(1, 1))
            grad_f, jac_g, hess_lag, suffix = self._grad_f_free, self._jac_g_free, self._hess_lag_free, "_free"
        functions = [
            _NumpyFunction("nlp_grad_f" + suffix, [sx, sp], [s1, sx], grad_f, ["x", "p"], ["f", "grad_f_x"], (0,)),
            _NumpyFunction("nlp_jac_g" + suffix, [sx, sp], [sg, jac_sp], jac_g, ["x", "p"], ["g", "jac_g_x"], (0,)),
            _NumpyFunction("nlp_hess_l" + suffix, [sx, sp, s1, sg], [hess_sp], hess_lag,
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
        ]
        self._cb[free_variable] = functions  # CasADi needs them while its solvers run
        return functions

    def _grad_f_free(self, x, p, out_f, out_grad):
        self.grad_f(x[:self.nx], p, out_f, out_grad[:self.nx])
        out_grad[self.nx] = 0.0

    def _jac_g_free(self, x, p, out_g, out_jac):
        self.jac_g(x[:self.nx], p, out_g, out_jac)

    def _hess_lag_free(self, x, p, lam_f, lam_g, out_h):
        self.hess_lag(x[:self.nx], p, lam_f, lam_g, out_h)

    def expressions(self, effort_weighed: bool = True):
        """x, p, f, g as MX, for IPOPT's function evaluations (line search) through the same node maps.

        ``effort_weighed`` False: for a stage whose effort weight p[1] is 0 (the kinematic one), f leaves the
        effort out, and a group none of whose rows are selected is not evaluated at all: the kinematic stage
        evaluated the 51 dynamic nodes' values at each trial point for rows it does not see and an effort that it
        multiplied by 0. f (w0 f1 + 0 f2 before) and g are the same to the bit."""
        X = ca.MX.sym("x", self.nx)
        w = ca.MX.sym("w", 3)
        P = ca.reshape(X[:self.n_ctrl_vars], self.n, NDOF)
        gs, f2 = [], 0
        self._last_values = []  # the callbacks below and what they call (CasADi needs them while its solvers run)
        for gr in self.groups:
            if not effort_weighed and not gr.any_kept:
                gs.append(ca.MX(gr.R * gr.N, 1))  # left out by the row selection below
                continue
            B0, B1, B2 = (ca.DM(gr.B[d]) for d in range(3))
            Zs = ca.vertcat(ca.mtimes(B0, P).T, ca.mtimes(B1, P).T, ca.mtimes(B2, P).T)
            args = [Zs]
            if gr.nw:
                args.append(ca.reshape(X[gr.col_offset:gr.col_offset + gr.N * gr.nw], gr.nw, gr.N))
            last = _LastValues(gr.f_val)
            values = _LastValuesFunction(last)
            self._last_values.append((last, values))
            G, eff = values(*args, ca.DM(gr.params))
            gs.append(ca.vec(G))
            f2 = f2 + ca.mtimes(eff, ca.DM(gr.effort_weights))
        Bt = ca.DM(self.problem.basis.matrices(self.problem.tracking_times)[0])
        E = ca.mtimes(Bt, P) - ca.DM(self.problem.tracking_reference)  # (N, 55)
        Wt = self.problem.tracking_weight_matrices()
        f1 = 0
        for i in np.flatnonzero(self.track_mask):
            f1 = f1 + ca.mtimes(E[:, int(i)].T, ca.mtimes(ca.DM(Wt[i]), E[:, int(i)]))
        g = ca.vertcat(*gs, ca.mtimes(_sparse_dm(self.Gc), X))
        if not self.all_rows:
            g = g[self.kept.tolist()]
        f = w[0] * f1 + w[1] * f2 if effort_weighed else w[0] * f1
        if self.sym_A is not None:
            f = f + w[2] * ca.sumsqr(ca.mtimes(_sparse_dm(self.sym_A), X[:self.n_ctrl_vars]) - ca.DM(self.sym_b))
        return X, w, f, g

    def bounds(self, constraints: str = "all", torque_limit_scale: float = 1.0):
        lb, ub = self.full_bounds(self.problem, constraints, torque_limit_scale)
        return lb[self.kept], ub[self.kept]

    @staticmethod
    def full_bounds(problem: StrideProblem, constraints: str = "all",
                    torque_limit_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the full constraint vector (node rows node-major per group, then continuity)."""
        per_group = problem.stage_bounds(constraints, torque_limit_scale)
        _, lbc, ubc = linear_rows(problem, constraints)
        return (np.concatenate([lb.reshape(-1, order="F") for lb, _ in per_group] + [lbc]),
                np.concatenate([ub.reshape(-1, order="F") for _, ub in per_group] + [ubc]))

    @staticmethod
    def bounded_rows(problem: StrideProblem, constraints: str = "all", torque_limit_scale: float = 1.0) -> np.ndarray:
        """Indices of the rows a stage bounds on at least one side."""
        lb, ub = StrideNLP.full_bounds(problem, constraints, torque_limit_scale)
        return np.flatnonzero(np.isfinite(lb) | np.isfinite(ub))
