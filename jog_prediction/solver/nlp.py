"""The stride NLP for IPOPT with derivatives assembled by the chain rule through the spline basis.

Every node constraint g_k depends on the control points only through z_k = (q, q', q'') at the node, which is
a constant linear map of them: z_k = M_k x. So dg_k/dx = J_k(z_k) M_k and the Hessian of the Lagrangian is
sum_k M_k^T H_k(z_k) M_k, with J_k and H_k the derivatives of ONE small SX function of 165 inputs, evaluated
for all nodes in one mapped call on both cores. This is what design/solver-notes.md measured as the fastest
exact-Hessian variant (one graph over all 495 variables took 3x longer per solve and 48 s to set up).
M_k is sparse twice over: DOF i of z only sees DOF i's control points, and a cubic B-spline has only 4 nonzero
basis functions at any time, so each node touches 4 of the 9 control points of each DOF.

The objective is w1 f1 + w2 f2: f1 (tracking) is quadratic in x with a constant Hessian; f2 (effort) is a sum
of node terms handled like the constraints. (w1, w2) are the NLP parameters, so one solver serves both stages.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..formulation.stride import StrideProblem, continuity_rows
from ..model.joints import NDOF

NZ = 3 * NDOF


class _NumpyFunction(ca.Callback):
    """A CasADi Function whose value is computed by a Python callable on numpy arrays."""

    def __init__(self, name: str, in_sp: list[ca.Sparsity], out_sp: list[ca.Sparsity], fn, in_names, out_names):
        ca.Callback.__init__(self)
        self._in_sp, self._out_sp, self._fn = in_sp, out_sp, fn
        self._in_names, self._out_names = in_names, out_names
        self.construct(name, {})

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
        # an output the caller does not want comes as None: compute into scratch space
        outs = [np.frombuffer(r, dtype=float) if r is not None else np.empty(sp.nnz())
                for r, sp in zip(res, self._out_sp)]
        self._fn(*ins, *outs)
        return 0

    def eval(self, arg):  # DM path (used by direct calls in tests)
        ins = [np.array(ca.DM(a).nonzeros()) for a in arg]
        outs = [np.zeros(sp.nnz()) for sp in self._out_sp]
        self._fn(*ins, *outs)
        return [ca.DM(sp, o) for sp, o in zip(self._out_sp, outs)]


class _Group:
    """One node group's mapped SX functions and the index maps that place its derivatives in the NLP's."""

    def __init__(self, group, basis, n: int, row_offset: int, threads: int):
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
        self.Bsup = np.stack([B[:, k, first[k]:first[k] + 4] for k in range(N)], axis=1)  # (3, N, 4)

        z = ca.SX.sym("z", NZ)
        p = ca.SX.sym("p", group.params.shape[0])
        g, tau_n = group.function(z[:NDOF], z[NDOF:2 * NDOF], z[2 * NDOF:], p)
        self.R = R = g.shape[0]
        lam = ca.SX.sym("lam", R)
        sig = ca.SX.sym("sig")
        effort = ca.sumsqr(tau_n)
        jac = ca.jacobian(g, z)
        hess, _ = ca.hessian(ca.dot(lam, g) + sig * effort, z)
        name = group.name
        self.f_val = ca.Function(f"{name}_val", [z, p], [g, effort]).map(N, "thread", threads)
        self.f_jac = ca.Function(f"{name}_jac", [z, p], [jac, ca.gradient(effort, z)]).map(N, "thread", threads)
        self.f_hess = ca.Function(f"{name}_hess", [z, p, lam, sig], [hess]).map(N, "thread", threads)
        self.jac_sp_node = jac.sparsity()
        self.hess_sp_node = hess.sparsity()
        self.hess_dense = self.hess_sp_node.nnz() == NZ * NZ
        self.row_offset = row_offset

        # structural pattern: rows of node k see the DOF columns of the node Jacobian (any of q, q', q'')
        jac_dense = np.array(ca.DM(self.jac_sp_node, 1.0).full()) != 0.0  # (R, 165)
        self.dof_pattern = jac_dense.reshape(R, 3, NDOF).any(axis=1)  # (R, 55)
        rr, ii = np.nonzero(self.dof_pattern)
        self.rows = (row_offset + np.arange(N)[:, None, None] * R + np.zeros((1, 4, 1), dtype=int) + rr[None, None, :])
        self.cols = (ii[None, None, :] * n + first[:, None, None] + np.arange(4)[None, :, None])
        self.L = len(rr)
        er, ec = (np.asarray(v) for v in self.jac_sp_node.get_triplet())
        self.je_d, je_i = ec // NDOF, ec % NDOF
        lidx = -np.ones((R, NDOF), dtype=int)
        lidx[rr, ii] = np.arange(len(rr))
        self.je_l = lidx[er, je_i]  # pattern index of each node-Jacobian nonzero

        hd = np.array(ca.DM(self.hess_sp_node, 1.0).full()) != 0.0
        self.dof_pairs = hd.reshape(3, NDOF, 3, NDOF).any(axis=(0, 2))  # (55, 55)


class StrideNLP:
    """f, g and their derivatives for one StrideProblem.

    ``rows`` (indices into the full constraint vector: every group's node rows, then the continuity rows)
    selects the rows IPOPT sees. A stage passes the rows it bounds: a row with no bounds constrains nothing,
    but it would still be a row of every KKT factorisation (the free torque rows of the first stages were
    half of the linear algebra's work). The node functions still compute every row; only the selection
    travels.
    """

    def __init__(self, problem: StrideProblem, threads: int = 2, rows: np.ndarray | None = None):
        selected = rows
        self.problem = problem
        n = problem.basis.n_ctrl
        self.n = n
        self.nx = n * NDOF
        self.groups: list[_Group] = []
        offset = 0
        for grp in problem.groups:
            gr = _Group(grp, problem.basis, n, offset, threads)
            self.groups.append(gr)
            offset += gr.R * gr.N
        self.n_node_rows = offset

        # constant pieces: tracking objective f1 = sum_i e_i' W_i e_i, e_i = Bt P_i - ref_i (quadratic in x)
        Bt = problem.basis.matrices(problem.tracking_times)[0]
        Wt = problem.tracking_weight_matrices()  # (55, N, N)
        ref = problem.tracking_reference  # (N, 55)
        self.track_H = 2.0 * np.einsum("kn,ikl,lm->inm", Bt, Wt, Bt, optimize=True)  # (55, n, n)
        self.track_lin = 2.0 * np.einsum("kn,ikl,li->ni", Bt, Wt, ref, optimize=True)  # (n, 55)
        self.track_const = float(np.einsum("ki,ikl,li->", ref, Wt, ref, optimize=True))
        self.track_mask = problem.tracking_dof_weights

        # continuity rows: linear in x
        X = ca.MX.sym("x", self.nx)
        gc, self.lbc, self.ubc = continuity_rows(problem, ca.reshape(X, n, NDOF))
        Gc = ca.Function("gc", [X], [ca.jacobian(gc, X)])(np.zeros(self.nx))
        self.Gc = np.array(ca.densify(Gc))
        self.nc = self.Gc.shape[0]
        self.ng_full = self.n_node_rows + self.nc

        # Jacobian sparsity: every group's (node, control point, pattern entry) triplets, then continuity
        crr, ccc = np.nonzero(self.Gc)
        rows = [gr.rows.reshape(-1) for gr in self.groups] + [self.n_node_rows + crr]
        cols = [gr.cols.reshape(-1) for gr in self.groups] + [ccc]
        jac_sp_full, jmap = ca.Sparsity.triplet(self.ng_full, self.nx, np.concatenate(rows).tolist(),
                                                np.concatenate(cols).tolist(), True)
        jmap = np.asarray(jmap)
        start = 0
        for gr in self.groups:
            size = gr.N * 4 * gr.L
            gmap = jmap[start:start + size].reshape(gr.N, 4, gr.L)
            # scatter target of node-Jacobian nonzero e of node k times basis jj: (N, nnz_e, 4)
            gr.jtarget = gmap[:, :, gr.je_l].transpose(0, 2, 1).reshape(-1)
            start += size
        self._jc_target = jmap[start:]
        self._jc_vals = self.Gc[crr, ccc]
        self._jnnz_full = jac_sp_full.nnz()
        kept = np.arange(self.ng_full) if selected is None else np.asarray(selected, dtype=np.int64)
        if kept.size and (np.any(np.diff(kept) <= 0) or kept[0] < 0 or kept[-1] >= self.ng_full):
            raise ValueError("rows must be increasing indices into the constraint vector")
        self.kept = kept
        self.ng = int(kept.size)
        self._all_rows = selected is None
        self.jac_sp, jsel = jac_sp_full.sub(kept.tolist(), list(range(self.nx)))
        self._jsel = np.asarray(jsel, dtype=np.int64)
        for gr in self.groups:  # a group none of whose rows are selected needs no Jacobian
            gr.any_kept = bool(np.any((kept >= gr.row_offset) & (kept < gr.row_offset + gr.R * gr.N)))

        # Hessian sparsity (upper triangle): coupled DOF pairs at control points sharing a node support,
        # plus the tracking blocks (dense within each DOF)
        Hpat = np.zeros((NDOF, n, NDOF, n), dtype=bool)
        for gr in self.groups:
            for f0 in np.unique(gr.first):
                Hpat[:, f0:f0 + 4, :, f0:f0 + 4] |= gr.dof_pairs[:, None, :, None]
        Hpat[np.arange(NDOF), :, np.arange(NDOF), :] = True
        Hpat = Hpat.reshape(self.nx, self.nx)
        hr, hc = np.nonzero(np.triu(Hpat | Hpat.T))
        self.hess_sp = ca.Sparsity.triplet(self.nx, self.nx, hr.tolist(), hc.tolist())
        hr, hc = self.hess_sp.get_triplet()
        self._hr, self._hc = np.asarray(hr), np.asarray(hc)
        lookup = -np.ones((self.nx, self.nx), dtype=np.int64)
        lookup[self._hr, self._hc] = np.arange(len(self._hr))
        for gr in self.groups:
            if gr.hess_dense:
                continue  # a dense node Hessian is contracted with einsum instead (cheaper than scattering)
            ha, hb = (np.asarray(v) for v in gr.hess_sp_node.get_triplet())
            da, ia, db, ib = ha // NDOF, ha % NDOF, hb // NDOF, hb % NDOF
            gr.hd = (da, db)
            f = gr.first[:, None, None, None]
            rows_g = ia[None, :, None, None] * n + f + np.arange(4)[None, None, :, None]
            cols_g = ib[None, :, None, None] * n + f + np.arange(4)[None, None, None, :]
            tgt = np.where(rows_g <= cols_g, lookup[rows_g, cols_g], -1)  # below the diagonal: mirrored
            assert not np.any((rows_g <= cols_g) & (tgt < 0)), "Hessian entry outside the declared pattern"
            tgt = tgt.reshape(-1)
            gr.hkeep = tgt >= 0
            gr.htarget = tgt[gr.hkeep]
        ti, tj, tl = np.meshgrid(np.flatnonzero(self.track_mask), np.arange(n), np.arange(n), indexing="ij")
        keep = tj <= tl
        self._ttarget = lookup[ti[keep] * n + tj[keep], ti[keep] * n + tl[keep]]
        self._tvals = self.track_H[ti[keep], tj[keep], tl[keep]]
        assert np.all(self._ttarget >= 0)
        self._buffers = {}

    # ---- helpers --------------------------------------------------------------------------------------
    def control_points(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float).reshape(NDOF, self.n).T  # (n, 55)

    def node_states(self, x: np.ndarray, gr: _Group) -> np.ndarray:
        P = self.control_points(x)
        Z = np.einsum("dkj,ji->dik", gr.B, P, optimize=True)  # (3, 55, N)
        return Z.reshape(NZ, gr.N)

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
        return f1, grad.T.reshape(-1)

    @staticmethod
    def _chain_vec(V: np.ndarray, gr: _Group) -> np.ndarray:
        """sum_k M_k^T v_k for node vectors V (165, N) -> gradient in x."""
        G = np.einsum("dik,dkj->ij", V.reshape(3, NDOF, gr.N), gr.B, optimize=True)  # (55, n)
        return G.reshape(-1)

    # ---- the functions IPOPT calls --------------------------------------------------------------------
    def objective_terms(self, x: np.ndarray) -> tuple[float, float]:
        f2 = 0.0
        for gr in self.groups:
            _, eff = self._call(gr.f_val, self.node_states(x, gr), gr.params)
            f2 += float(eff @ gr.effort_weights)
        f1, _ = self._tracking(self.control_points(x))
        return f1, f2

    def g_value(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float).ravel()
        parts = [self._call(gr.f_val, self.node_states(x, gr), gr.params)[0] for gr in self.groups]
        return self._select(np.concatenate(parts + [self.Gc @ x]))

    def _select(self, g_full: np.ndarray) -> np.ndarray:
        return g_full if self._all_rows else g_full[self.kept]

    def full_multipliers(self, lam_g: np.ndarray) -> np.ndarray:
        """Multipliers of the selected rows placed in the full constraint vector (0 elsewhere)."""
        if self._all_rows:
            return np.asarray(lam_g, dtype=float).ravel()
        out = np.zeros(self.ng_full)
        out[self.kept] = np.asarray(lam_g, dtype=float).ravel()
        return out

    def grad_f(self, x, p, out_f, out_grad):
        w1, w2 = float(p[0]), float(p[1])
        f1, g1 = self._tracking(self.control_points(x))
        f, grad = w1 * f1, w1 * g1
        if w2 != 0.0:
            for gr in self.groups:
                if not np.any(gr.effort_weights):
                    continue
                Z = self.node_states(x, gr)
                _, eff = self._call(gr.f_val, Z, gr.params)
                _, geff = self._call(gr.f_jac, Z, gr.params)
                f += w2 * float(eff @ gr.effort_weights)
                grad = grad + w2 * self._chain_vec(geff.reshape(gr.N, NZ).T * gr.effort_weights[None, :], gr)
        out_f[:] = f
        out_grad[:] = grad

    def jac_g(self, x, p, out_g, out_jac):
        nz = np.zeros(self._jnnz_full)
        parts = []
        for gr in self.groups:
            if not gr.any_kept:
                parts.append(np.zeros(gr.R * gr.N))
                continue
            Z = self.node_states(x, gr)
            G, _ = self._call(gr.f_val, Z, gr.params)
            J, _ = self._call(gr.f_jac, Z, gr.params)
            Bd = gr.Bsup[gr.je_d].transpose(1, 0, 2)  # (N, nnz_e, 4)
            contrib = J.reshape(gr.N, -1)[:, :, None] * Bd
            nz += np.bincount(gr.jtarget, weights=contrib.reshape(-1), minlength=nz.size)
            parts.append(G)
        nz[self._jc_target] += self._jc_vals
        out_g[:] = self._select(np.concatenate(parts + [self.Gc @ x]))
        out_jac[:] = nz if self._all_rows else nz[self._jsel]

    def hess_lag(self, x, p, lam_f, lam_g, out_h):
        w1, w2 = float(p[0]), float(p[1])
        sf = float(lam_f[0])
        Hx = None
        lam_g = self.full_multipliers(lam_g)
        nz = np.zeros(self.hess_sp.nnz())
        for gr in self.groups:
            lam = lam_g[gr.row_offset: gr.row_offset + gr.R * gr.N]  # node-major = (R, N) column-major
            sig = sf * w2 * gr.effort_weights
            if not (np.any(lam) or np.any(sig)):
                continue  # e.g. the dynamic rows in the kinematic stage: nothing of theirs in the Lagrangian
            (H,) = self._call(gr.f_hess, self.node_states(x, gr), gr.params, lam.reshape(gr.N, gr.R).T,
                              sig[None, :])
            if gr.hess_dense:
                Hd = H.reshape(gr.N, 3, NDOF, 3, NDOF)  # column-major (165, 165) per node, symmetric
                blk = np.einsum("kdieb,dkj,ekl->kijbl", Hd, gr.Bsup, gr.Bsup, optimize=True)
                if Hx is None:
                    Hx = np.zeros((NDOF, self.n, NDOF, self.n))
                for k in range(gr.N):
                    f0 = gr.first[k]
                    Hx[:, f0:f0 + 4, :, f0:f0 + 4] += blk[k]
            else:
                H = H.reshape(gr.N, -1)
                da, db = gr.hd
                Ba = gr.Bsup[da].transpose(1, 0, 2)  # (N, nnz_h, 4)
                Bb = gr.Bsup[db].transpose(1, 0, 2)
                contrib = (H[:, :, None, None] * Ba[:, :, :, None] * Bb[:, :, None, :]).reshape(-1)
                nz += np.bincount(gr.htarget, weights=contrib[gr.hkeep], minlength=nz.size)
        if Hx is not None:
            nz += Hx.reshape(self.nx, self.nx)[self._hr, self._hc]
        if w1 != 0.0:
            nz[self._ttarget] += sf * w1 * self._tvals
        out_h[:] = nz

    # ---- CasADi wrappers --------------------------------------------------------------------------------
    def casadi_functions(self):
        sx = ca.Sparsity.dense(self.nx)
        sp = ca.Sparsity.dense(2)
        s1 = ca.Sparsity.dense(1)
        sg = ca.Sparsity.dense(self.ng)
        self._cb = [
            _NumpyFunction("nlp_grad_f", [sx, sp], [s1, sx], self.grad_f, ["x", "p"], ["f", "grad_f_x"]),
            _NumpyFunction("nlp_jac_g", [sx, sp], [sg, self.jac_sp], self.jac_g, ["x", "p"], ["g", "jac_g_x"]),
            _NumpyFunction("nlp_hess_l", [sx, sp, s1, sg], [self.hess_sp], self.hess_lag,
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
        ]
        return self._cb

    def expressions(self):
        """x, p, f, g as MX, for IPOPT's function evaluations (line search) through the same node maps."""
        X = ca.MX.sym("x", self.nx)
        w = ca.MX.sym("w", 2)
        P = ca.reshape(X, self.n, NDOF)
        gs, f2 = [], 0
        for gr in self.groups:
            B0, B1, B2 = (ca.DM(gr.B[d]) for d in range(3))
            Zs = ca.vertcat(ca.mtimes(B0, P).T, ca.mtimes(B1, P).T, ca.mtimes(B2, P).T)
            G, eff = gr.f_val(Zs, ca.DM(gr.params))
            gs.append(ca.vec(G))
            f2 = f2 + ca.mtimes(eff, ca.DM(gr.effort_weights))
        Bt = ca.DM(self.problem.basis.matrices(self.problem.tracking_times)[0])
        E = ca.mtimes(Bt, P) - ca.DM(self.problem.tracking_reference)  # (N, 55)
        Wt = self.problem.tracking_weight_matrices()
        f1 = 0
        for i in np.flatnonzero(self.track_mask):
            f1 = f1 + ca.mtimes(E[:, int(i)].T, ca.mtimes(ca.DM(Wt[i]), E[:, int(i)]))
        g = ca.vertcat(*gs, ca.mtimes(ca.DM(self.Gc), X))
        if not self._all_rows:
            g = g[self.kept.tolist()]
        return X, w, w[0] * f1 + w[1] * f2, g

    def bounds(self, constraints: str = "all", torque_limit_scale: float = 1.0):
        lb, ub = self.full_bounds(self.problem, constraints, torque_limit_scale)
        return lb[self.kept], ub[self.kept]

    @staticmethod
    def full_bounds(problem: StrideProblem, constraints: str = "all",
                    torque_limit_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of the full constraint vector (node rows node-major per group, then continuity)."""
        per_group = problem.stage_bounds(constraints, torque_limit_scale)
        X = ca.MX.sym("x", problem.n_variables)
        _, lbc, ubc = continuity_rows(problem, ca.reshape(X, problem.basis.n_ctrl, NDOF))
        return (np.concatenate([lb.reshape(-1, order="F") for lb, _ in per_group] + [lbc]),
                np.concatenate([ub.reshape(-1, order="F") for _, ub in per_group] + [ubc]))

    @staticmethod
    def bounded_rows(problem: StrideProblem, constraints: str = "all", torque_limit_scale: float = 1.0) -> np.ndarray:
        """Indices of the rows a stage bounds on at least one side."""
        lb, ub = StrideNLP.full_bounds(problem, constraints, torque_limit_scale)
        return np.flatnonzero(np.isfinite(lb) | np.isfinite(ub))
