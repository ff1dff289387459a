"""MUMPS's analysis kept for the next IPOPT run whose KKT matrix has the same pattern.

IPOPT builds a new linear solver for every run, and with it a new MUMPS instance whose first step is the analysis
(job 1: the AMD ordering and the symbolic factorisation): 0.3-0.47 s on the last stage's KKT matrix (order 33,869,
1.05 M nonzeros), once per IPOPT run. A re-plan (another load, body mass or strength on the same time grid) and
a stage's exact continuation run on a matrix of the same pattern, so that analysis is the same every time: with
``mumps_permuting_scaling`` 0 and ``mumps_scaling`` 0 (config/solver.yaml) MUMPS's analysis reads the pattern
alone, not the values.

So a small library with the soname of CasADi's MUMPS (``libcoinmumps.so.3``) stands between IPOPT and MUMPS, loaded
before IPOPT's plugin as solver/mumps_blas.py's library is. IPOPT's MUMPS structure becomes a proxy of a real
instance of ours, and an instance outlives the IPOPT run that made it (at most ``MAX_IDLE`` of them, the longest
idle ended first). An analysis whose pattern (n, the row and column indices, the analysis's ICNTL) equals that of
an idle instance's analysis takes that instance, analysis and all, instead of analysing anew: MUMPS then factorises
in the same order, so the run's every number is the one a fresh analysis gives. (Session 35 gave MUMPS the earlier
analysis's pivot order as the user's instead: its own analysis of that order eliminated differently, at 3.9x the
operations; docs/formulation.md "Speed (session 35)".) The +10 % load re-plan in a process that had solved a task on
its grid: 2.9 -> 2.0-2.5 s, the same 13 iterations and objective to the bit (docs/formulation.md "Speed (session 36)").

Every call to MUMPS runs under one lock, as the process's threads share the instances. The peak RSS of the stride's
bench grew 679 -> 726 MB with them (the idle instances hold their factors).

$JOG_PREDICTION_MUMPS_ANALYSIS=fresh analyses every run (IPOPT's own way). Where the compiler or CasADi's MUMPS
header is missing, or CasADi's MUMPS is loaded already, every run analyses anew, with a line on standard error.
"""
from __future__ import annotations

import ctypes
import os
import sys
import threading
from pathlib import Path

from .mumps_blas import casadi_library_loaded

ENV = "JOG_PREDICTION_MUMPS_ANALYSIS"
SONAME = "libcoinmumps.so.3"
MAX_IDLE = 4  # idle instances kept: the stages' and a re-plan's patterns (each holds its factors: ~20 MB)

_lock = threading.Lock()
_state: dict[str, object] = {}

_SOURCE = r"""
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "dmumps_c.h"

/* A real MUMPS instance; IPOPT's structure bound to it is its proxy (0 while it is idle). */
typedef struct inst {
    DMUMPS_STRUC_C r;
    DMUMPS_STRUC_C *proxy;
    int analysed;                                  /* holds a successful analysis of this pattern: */
    MUMPS_INT n; MUMPS_INT8 nnz; MUMPS_INT *irn, *jcn; MUMPS_INT icntl[60];
    unsigned long idle_since;
    struct inst *next;
} inst;

static void (*real)(DMUMPS_STRUC_C *) = 0;
static pthread_mutex_t mu = PTHREAD_MUTEX_INITIALIZER;
static inst *all = 0;
static unsigned long ticks = 0;
static int max_idle = 0;
static long n_analyses = 0, n_reused = 0;

int jp_configure(const char *path, int idle) {
    pthread_mutex_lock(&mu);
    if (!real) {
        void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        if (h) real = (void (*)(DMUMPS_STRUC_C *))dlsym(h, "dmumps_c");
    }
    max_idle = idle;
    int ok = real != 0;
    pthread_mutex_unlock(&mu);
    return ok;
}

void jp_stats(long *analyses, long *reused, long *idle) {
    pthread_mutex_lock(&mu);
    long k = 0; for (inst *i = all; i; i = i->next) if (!i->proxy) k++;
    *analyses = n_analyses; *reused = n_reused; *idle = k;
    pthread_mutex_unlock(&mu);
}

/* What IPOPT (and CasADi's MUMPS linsol) set before a call; everything else is MUMPS's own state. */
static void take_inputs(inst *i, const DMUMPS_STRUC_C *p) {
    DMUMPS_STRUC_C *r = &i->r;
    r->job = p->job; r->n = p->n; r->nz = p->nz; r->nnz = p->nnz; r->irn = p->irn; r->jcn = p->jcn; r->a = p->a;
    r->rhs = p->rhs; r->nrhs = p->nrhs; r->lrhs = p->lrhs;
    memcpy(r->icntl, p->icntl, sizeof r->icntl);
    memcpy(r->cntl, p->cntl, sizeof r->cntl);
}

/* The proxy shows the instance's state, as if it were the instance (its own instance number aside). */
static void give_back(inst *i, DMUMPS_STRUC_C *p) {
    MUMPS_INT number = p->instance_number;
    memcpy(p, &i->r, sizeof *p);
    p->instance_number = number;
}

static void forget_pattern(inst *i) { free(i->irn); free(i->jcn); i->irn = i->jcn = 0; i->analysed = 0; }

static void end(inst *d) {
    d->r.job = -2; real(&d->r);
    inst **pp = &all; while (*pp != d) pp = &(*pp)->next; *pp = d->next;
    forget_pattern(d); free(d);
}

static int same_pattern(const inst *i, const DMUMPS_STRUC_C *p, MUMPS_INT8 nnz) {
    if (i->proxy || !i->analysed || i->r.sym != p->sym || i->n != p->n || i->nnz != nnz) return 0;
    for (int k = 4; k < 60; k++) if (i->icntl[k] != p->icntl[k]) return 0;  /* ICNTL(1-4): printing */
    return !memcmp(i->irn, p->irn, nnz * sizeof(MUMPS_INT)) && !memcmp(i->jcn, p->jcn, nnz * sizeof(MUMPS_INT));
}

static inst *bound_to(const DMUMPS_STRUC_C *p) { for (inst *i = all; i; i = i->next) if (i->proxy == p) return i; return 0; }

void dmumps_c(DMUMPS_STRUC_C *p) {
    pthread_mutex_lock(&mu);
    if (!real) { fprintf(stderr, "jog_prediction: MUMPS's interposer called before it was configured\n"); abort(); }
    int job = p->job;
    if (job == -1) {
        inst *i = calloc(1, sizeof *i);
        i->r.sym = p->sym; i->r.par = p->par; i->r.comm_fortran = p->comm_fortran; i->r.job = -1;
        real(&i->r);
        i->proxy = p; i->next = all; all = i;
        give_back(i, p);
        pthread_mutex_unlock(&mu);
        return;
    }
    inst *i = bound_to(p);
    if (!i) { fprintf(stderr, "jog_prediction: MUMPS called with a structure it did not initialise (job %d)\n", job); abort(); }
    if (job == -2) {
        memcpy(i->r.icntl, p->icntl, 4 * sizeof(MUMPS_INT));  /* IPOPT's printing, for a termination here */
        i->proxy = 0; i->idle_since = ++ticks;
        if (!i->analysed) end(i);
        long idle = 0; for (inst *k = all; k; k = k->next) if (!k->proxy) idle++;
        for (; idle > max_idle; idle--) {
            inst *oldest = 0;
            for (inst *k = all; k; k = k->next) if (!k->proxy && (!oldest || k->idle_since < oldest->idle_since)) oldest = k;
            end(oldest);
        }
        pthread_mutex_unlock(&mu);
        return;
    }
    MUMPS_INT8 nnz = p->nnz ? p->nnz : p->nz;
    if (job == 1) {
        inst *hit = 0;
        for (inst *k = all; k && !hit; k = k->next) if (same_pattern(k, p, nnz)) hit = k;
        if (hit) {  /* the analysed instance takes the place of this proxy's fresh one */
            memcpy(i->r.icntl, p->icntl, 4 * sizeof(MUMPS_INT));
            end(i);
            hit->proxy = p; take_inputs(hit, p); hit->r.info[0] = 0;
            give_back(hit, p);
            n_reused++;
            pthread_mutex_unlock(&mu);
            return;
        }
    }
    take_inputs(i, p);
    real(&i->r);
    if (job == 1 || job == 4 || job == 6) {
        forget_pattern(i);
        n_analyses++;
        if (job == 1 && i->r.info[0] >= 0) {
            size_t bytes = (size_t)nnz * sizeof(MUMPS_INT);
            i->irn = malloc(bytes); i->jcn = malloc(bytes);
            if (i->irn && i->jcn) {
                memcpy(i->irn, p->irn, bytes); memcpy(i->jcn, p->jcn, bytes);
                i->analysed = 1; i->n = p->n; i->nnz = nnz;
                memcpy(i->icntl, p->icntl, sizeof i->icntl);
            } else forget_pattern(i);
        }
    }
    give_back(i, p);
    pthread_mutex_unlock(&mu);
}
"""


def _casadi_dir() -> Path:
    import casadi

    return Path(casadi.__file__).parent


def _build() -> Path:
    from ..dynamics.codegen import cached_c_library

    header = _casadi_dir() / "include" / "coin-or" / "mumps" / "dmumps_c.h"
    if not header.exists():
        raise RuntimeError(f"CasADi's MUMPS header {header} is missing")
    return cached_c_library("mumps_analysis", _SOURCE, flags=(f"-I{header.parent}",),
                            link=(f"-Wl,-soname,{SONAME}", "-ldl", "-lpthread"))


def keep_analyses() -> str:
    """Load the library that keeps MUMPS's analyses between IPOPT runs (once per process, before IPOPT's plugin and
    after solver/mumps_blas.py's); returns what MUMPS does, in words."""
    with _lock:
        if "mode" in _state:
            return str(_state["mode"])
        _state["mode"] = "a fresh analysis every IPOPT run"
        if os.environ.get(ENV, "").strip().lower() == "fresh":
            return str(_state["mode"])
        why = ""
        try:
            if casadi_library_loaded(SONAME):
                raise RuntimeError("CasADi's MUMPS is loaded already")
            real = _casadi_dir() / SONAME
            if not real.exists():
                raise RuntimeError(f"{real} is missing")
            handle = ctypes.CDLL(str(_build()))
            if not handle.jp_configure(str(real).encode(), MAX_IDLE):
                raise RuntimeError(f"{real} has no dmumps_c")
            _state["handle"] = handle
            _state["mode"] = f"analyses kept for the same pattern (up to {MAX_IDLE} idle instances)"
        except (OSError, RuntimeError) as exc:  # RuntimeError: no compiler, or the compile failed
            why = str(exc)
        if why:
            print(f"jog_prediction: MUMPS analyses every IPOPT run anew: {why}", file=sys.stderr, flush=True)
        return str(_state["mode"])


def analysis_counts() -> dict[str, int] | None:
    """How many analyses MUMPS ran and how many were taken from an earlier run in this process, and how many
    instances are idle; None where the library is not loaded."""
    handle = _state.get("handle")
    if handle is None:
        return None
    out = [ctypes.c_long() for _ in range(3)]
    handle.jp_stats(*(ctypes.byref(v) for v in out))
    return {"analyses": out[0].value, "reused": out[1].value, "idle": out[2].value}
