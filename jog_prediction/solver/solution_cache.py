"""Earlier solutions as starting points: a task solved before starts its last stage from that solution.

A solve's final primal-dual point (the full NLP variables, bound and row multipliers of the last stage) is
stored on disk under a key that hashes everything the problem is made of: the model (URDF: subject and
loads), the gait plan, the formulation settings (not the time limit), the tracking reference, the node
functions' expression graphs and the initial guess. Another solve with the same key runs only the last stage
(every constraint at its real limit) from there; IPOPT still runs and its result is still checked (the
pipeline audits every solution). A start that does not converge falls back to the full staged solve.

A task not solved before but differing from a stored one only in its loads (backpack, hand: the thesis's load
studies) or its subject's body mass and strength starts the same way from the stored solution with the nearest
masses (``load_nearest``): the variables, rows and time grid are the same, only the node functions' parameters
differ (formulation/stride.py: the loads' inertias, the subject's numbers). A subject of another stature or sex
has another reference motion and plan: no such start. (From the unloaded thesis task the 40 lb
backpack's last stage converges in 63 iterations, a 10 % heavier one from the 40 lb solution in 9: a start that
nearly holds its task's rows runs with a small barrier parameter, solver/ipopt.py.)

A straight stride differing from stored ones only in its speed (or step length) starts from the one at the nearest
speed (``load_nearest_speed``): another speed is another NLP (time grid, footholds), so what is stored for it is
the solution's deviation from its tracking reference, which solver/speed_start.py carries onto the new speed's
reference at the same stride phase.

Where: ``$JOG_PREDICTION_CACHE/solutions`` (default ``~/.cache/jog_prediction/solutions``), one ``.npz`` per
key, written to a temporary name and renamed (concurrent solves never read half a file). The look-ups compare
the files' headers (structure, loads, body mass and strength, speed family and speed), which a process reads once per file version.
"""
from __future__ import annotations

import dataclasses
import hashlib
import os
import tempfile
import threading
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence, TypeVar

import numpy as np

from ..formulation.stride import StrideProblem
from ..object_cache import ObjectCache
from .speed_start import mappable, reference_deviation

FORMAT = 2  # bump when the stored arrays change meaning


@dataclass(frozen=True)
class WarmStart:
    """A final stage's primal-dual point: x (control points, then the lifted node variables), the bound
    multipliers and the multipliers of the full constraint vector (rows the stage did not bound: 0)."""

    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    origin: str = ""  # "": this very problem's; else what the stored one differs in (e.g. "loads 0 / 0 kg")
    stored: bool = True  # False: solved just before, in the same request (pipeline: the unloaded task first)


def cache_root() -> Path:
    root = os.environ.get("JOG_PREDICTION_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "jog_prediction")
    return Path(root) / "solutions"


def _what_it_solves(problem: StrideProblem):
    """The problem's settings without how a solve runs: the time limit, the cached start's own options and whether the
    node functions are compiled (the same values to the bit: solver/nlp.py)."""
    return dataclasses.replace(problem.settings, max_wall_time_s=0.0, cached_start_effort_hessian="",
                               cached_start_max_iter=0, cached_start_mu_init=0.0, cached_start_near_violation=0.0,
                               cached_start_perturb_dec_fact=0.0, compile_node_functions="")


def _hash(texts: Sequence[str], blobs: Iterable[bytes]) -> str:
    """The keys' digest: the format and each text, each closed by a NUL, then the binary parts."""
    h = hashlib.sha256()
    for part in (f"format {FORMAT}", *texts):
        h.update(part.encode())
        h.update(b"\0")
    for blob in blobs:
        h.update(blob)
    return h.hexdigest()[:32]


def _arrays(problem: StrideProblem) -> list[bytes]:
    return [np.ascontiguousarray(arr, dtype=float).tobytes()
            for arr in (problem.tracking_reference, problem.tracking_times, problem.x0, problem.lbx, problem.ubx)]


def problem_key(problem: StrideProblem) -> str:
    """A hash of what makes the problem: equal keys, equal NLPs."""
    # the groups' parameters too: the subject's numbers and the loads are inputs of the node functions, which
    # every subject shares (the URDF holds them as well)
    return _hash((problem.human.to_urdf(), repr(problem.plan), repr(_what_it_solves(problem))),
                 [*_arrays(problem), *(_function_digest(group.function) for group in problem.groups),
                  *(np.ascontiguousarray(group.params, dtype=float).tobytes() for group in problem.groups),
                  # a step: which one, and the right step's junction states
                  *([problem.boundary.key()] if problem.boundary is not None else [])])


# Serialising a node function took ~0.01-0.025 s, twice per group and task (look-up and store) while a request
# waited; the functions are kept (formulation/stride.py: one set for every subject and load), so their digests
# are kept with them.
_DIGESTS: ObjectCache[bytes] = ObjectCache(kept=16)


def _function_digest(function) -> bytes:
    return _DIGESTS.get(function, lambda: hashlib.sha256(function.serialize().encode()).digest())


def structure_key(problem: StrideProblem) -> str:
    """A hash of the problem without its loads and its subject's body mass and strength: equal keys, the same
    variables, rows and time grid (the stature, sex, plan, settings, reference and bounds equal: none of them
    depends on the masses or the strength, which reach the node functions as parameters), so one's solution is a
    start for the other."""
    subject = problem.human.subject
    return _hash((repr((subject.stature_m, subject.sex)), repr(problem.human.dof_names), repr(problem.plan),
                  repr(_what_it_solves(problem))),
                 [*_arrays(problem),
                  *(f"{group.name} {group.rows.blocks} {group.times.size}".encode() for group in problem.groups),
                  # which step; the right step's junction states change with the loads
                  *([problem.boundary.step.encode()] if problem.boundary is not None else [])])


def speed_family_key(problem: StrideProblem) -> str:
    """A hash of the problem without its speed: equal keys, the same model, settings, gait, path and spline, so
    one's motion maps onto the other at the same stride phase (solver/speed_start.py). The speed, step length,
    stride time, footholds and time grid may differ."""
    plan = problem.plan
    same = (plan.gait, plan.formulation, plan.path, plan.stature_m, plan.contact_pattern, plan.heading_rad,
            plan.foot_layout, plan.radius_m, plan.foot_point, plan.start_s)
    return _hash((problem.human.to_urdf(), repr(same), repr(_what_it_solves(problem)),
                  repr(problem.tracked.tolist()), repr(problem.tracking_reference.shape)),
                 [*(f"{group.name} {group.rows.blocks}".encode() for group in problem.groups),
                  *([problem.boundary.key()] if problem.boundary is not None else [])])


@dataclass(frozen=True)
class SpeedNeighbour:
    """A stored solution of the same problem at another speed: its deviation from its tracking reference
    (solver/speed_start.py) and what it was."""

    deviation: np.ndarray
    speed_mps: float
    step_length_m: float

    @property
    def origin(self) -> str:
        return f"{self.speed_mps:g} m/s, step length {self.step_length_m:.4g} m"


def _loads(problem: StrideProblem) -> np.ndarray:
    return np.array([problem.human.loads.backpack_kg, problem.human.loads.left_hand_kg])


def _mass_strength(problem: StrideProblem) -> np.ndarray:
    return np.array([problem.human.subject.mass_kg, problem.human.subject.strength_scale])


class SolutionCache:
    def __init__(self, root: str | os.PathLike[str] | None = None) -> None:
        self.root = Path(root) if root is not None else cache_root()

    def _path(self, problem: StrideProblem) -> Path:
        return self.root / f"stride_{problem_key(problem)}.npz"

    def load(self, problem: StrideProblem) -> WarmStart | None:
        path = self._path(problem)
        try:
            with np.load(path) as data:
                return WarmStart(np.array(data["x"]), np.array(data["lam_x"]), np.array(data["lam_g"]))
        except _UNREADABLE:
            return None  # none stored, or unreadable: solve from the start

    def store(self, problem: StrideProblem, warm: WarmStart) -> Path:
        self.root.mkdir(parents=True, exist_ok=True)
        path = self._path(problem)
        fd, tmp = tempfile.mkstemp(dir=self.root, suffix=".npz.tmp")
        try:
            mapped = {}
            if mappable(problem) and warm.x.size >= problem.n_variables:  # what a stride at another speed starts from
                mapped = dict(family=np.array(speed_family_key(problem)),
                              speed=np.array([problem.plan.speed_mps, problem.plan.step_length_m]),
                              deviation=reference_deviation(problem, warm.x))
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, x=warm.x, lam_x=warm.lam_x, lam_g=warm.lam_g,
                         structure=np.array(structure_key(problem)), loads_kg=_loads(problem),
                         subject=_mass_strength(problem), **mapped)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path

    def index(self) -> int:
        """Read the headers of the files stored since the last look-up now (the node does at warm-up, so that
        its first re-plan does not); returns how many files are starts."""
        return len(self._headers())

    def _headers(self) -> list[tuple[Path, _Header]]:
        """Each stored file's header, read once per file version: a look-up then costs a directory listing and a
        stat per file, not a zip read (0.3 ms each, twice per solve: a study's cache of thousands of tasks would
        have cost the node's re-plans seconds)."""
        try:
            entries = [e for e in os.scandir(self.root) if e.name.startswith("stride_") and e.name.endswith(".npz")]
        except OSError:
            return []  # no cache yet
        with _HEADERS_LOCK:
            known = _HEADERS.setdefault(str(self.root.absolute()), {})
            now: dict[str, tuple[tuple[int, ...], _Header | None]] = {}
            for entry in sorted(entries, key=lambda e: e.name):
                try:
                    st = entry.stat()
                except OSError:
                    continue  # removed since the listing
                # a store replaces the file by a new one (os.replace): another inode and times
                stamp = (st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
                old = known.get(entry.name)
                now[entry.name] = old if old is not None and old[0] == stamp else (stamp, _read_header(entry.path))
            known.clear()
            known.update(now)
        return [(self.root / name, header) for name, (_, header) in now.items() if header is not None]

    def load_nearest(self, problem: StrideProblem) -> WarmStart | None:
        """The stored solution of the same problem with the nearest masses (the sum of the |differences| of the
        loads and the body mass, then the nearest strength), or None."""
        want, loads, (mass, strength) = structure_key(problem), _loads(problem), _mass_strength(problem)
        near = sorted((float(np.abs(np.asarray(h.loads_kg) - loads).sum() + abs(h.subject[0] - mass)),
                       abs(h.subject[1] - strength), str(path), (h.loads_kg, h.subject))
                      for path, h in self._headers()
                      if h.structure == want and h.loads_kg is not None and h.subject is not None)

        def origin(other) -> str:
            (backpack, hand), (m, s) = other
            return (f"backpack {backpack:g} kg, left hand {hand:g} kg" + (f", body mass {m:g} kg" if m != mass else "")
                    + (f", strength x {s:g}" if s != strength else ""))

        return _first_readable(((path, other) for *_, path, other in near), lambda data, other: WarmStart(
            np.array(data["x"]), np.array(data["lam_x"]), np.array(data["lam_g"]), origin=origin(other)))

    def load_nearest_speed(self, problem: StrideProblem) -> SpeedNeighbour | None:
        """The stored solution of the same straight stride at the nearest other speed (then step length), or None
        (solver/speed_start.py)."""
        if not mappable(problem):
            return None
        want = speed_family_key(problem)
        here = (problem.plan.speed_mps, problem.plan.step_length_m)
        near = sorted((abs(h.speed[0] - here[0]), abs(h.speed[1] - here[1]), str(path), h.speed)
                      for path, h in self._headers() if h.family == want and h.speed is not None)
        return _first_readable(((path, speed) for *_, path, speed in near), lambda data, speed: SpeedNeighbour(
            np.array(data["deviation"], dtype=float), speed[0], speed[1]))


T = TypeVar("T")


def _first_readable(candidates: Iterable[tuple[str, Any]], read: Callable[[Any, Any], T]) -> T | None:
    """``read(file's arrays, what its header said)`` of the first candidate file, nearest first, that can still be
    read (removed or damaged since its header was read: the next one)."""
    for path, header_value in candidates:
        try:
            with np.load(path) as data:
                return read(data, header_value)
        except _UNREADABLE:
            continue
    return None


@dataclass(frozen=True)
class _Header:
    """What the look-ups compare a stored file by (None: not in that file, e.g. stored by an older format)."""

    structure: str | None
    loads_kg: tuple[float, float] | None
    subject: tuple[float, float] | None  # body mass (kg), strength scale
    family: str | None
    speed: tuple[float, float] | None  # speed (m/s), step length (m)


_UNREADABLE = (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile)
# cache directory -> file name -> (stat stamp, header or None for an unreadable file); per process, shared by every
# SolutionCache of a directory (the pipeline makes one per task)
_HEADERS: dict[str, dict[str, tuple[tuple[int, ...], _Header | None]]] = {}
_HEADERS_LOCK = threading.Lock()


def _read_header(path: str) -> _Header | None:
    def pair(data, name):
        return tuple(float(v) for v in np.asarray(data[name], dtype=float)[:2]) if name in data.files else None

    try:
        with np.load(path) as data:
            files = data.files
            return _Header(str(data["structure"]) if "structure" in files else None, pair(data, "loads_kg"),
                           pair(data, "subject"), str(data["family"]) if "family" in files else None,
                           pair(data, "speed"))
    except _UNREADABLE:
        return None  # not a start
