"""C code generation of CasADi Functions, compiled with the system C compiler and cached on disk.

The cache key is a hash of the Function's serialised expression graph plus the compiler flags, so a changed
formulation or model tree compiles once and is reused by every later process (the subject and the loads are
inputs of the node functions, not part of their graph: formulation/stride.py). Functions that are expensive to
build (the node derivatives) are also found by a recipe, what they are derived from, so that a later process
loads their libraries without building them (``compiled_by_recipe``).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Sequence

import casadi as ca


def cache_dir() -> Path:
    root = os.environ.get("JOG_PREDICTION_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "jog_prediction")
    path = Path(root) / "codegen"
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        raise RuntimeError("no C compiler found (install gcc, or set CC) - needed for compiled CasADi functions")
    return cc


ENV = "JOG_PREDICTION_COMPILE"
_compile_s = 0.0  # seconds spent compiling in this process (the one-time cost, reported apart from solves)
_lock = threading.Lock()


def compile_flags(setting: str) -> tuple[str, ...]:
    """The compiler flags to use: $JOG_PREDICTION_COMPILE if set ("0", "off" or "": none; "1" or "on": -O1;
    anything else: the flags), else ``setting`` (config/solver.yaml; "": none, i.e. CasADi's SX virtual machine)."""
    value = os.environ.get(ENV)
    value = setting if value is None else value.strip()
    if value.lower() in ("", "0", "off", "no", "false"):
        return ()
    if value.lower() in ("1", "on", "yes", "true"):
        return ("-O1",)
    return tuple(value.split())


def compile_seconds() -> float:
    """Seconds this process has spent compiling so far."""
    return _compile_s


def compiled_by_recipe(recipe: str | None, build: Callable[[], Sequence[ca.Function]],
                       flags: tuple[str, ...] = ("-O1",)) -> tuple[ca.Function, ...]:
    """The functions that ``build`` makes, compiled (each as ``compiled``; the compilers run two at a time, gcc uses
    one core, and the compile time counted is the batch's wall time). They are found by ``recipe`` (text that
    determines them: e.g. the expressions they are derived from and the code that derives them) before anything
    is built: building large derivative functions and serialising them for ``compiled``'s key took a fresh process
    ~1.4 s for the dynamic node. On a miss (or a library gone; or ``recipe`` None: no look-up), ``build``, compile
    and record the libraries."""
    cc = compiler()
    key = hashlib.sha256("|".join((recipe or "", ca.__version__, cc, " ".join(flags))).encode()).hexdigest()[:20]
    manifest = cache_dir() / f"recipe_{key}.txt"
    if recipe is not None and manifest.exists():
        entries = [line.split(" ", 1) for line in manifest.read_text().splitlines() if line]
        if entries and all(len(e) == 2 and Path(e[1]).exists() for e in entries):
            return tuple(ca.external(name, path) for name, path in entries)
    fns = tuple(build())
    started, spent = time.perf_counter(), []
    with ThreadPoolExecutor(max_workers=2) as pool:
        libs = tuple(pool.map(lambda f: _library(f, flags, spent), fns))
    _count_compile(started, spent)
    if recipe is not None:
        tmp = manifest.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text("".join(f"{f.name()} {lib}\n" for f, lib in zip(fns, libs)))
        os.replace(tmp, manifest)  # atomic, as the libraries
    return tuple(ca.external(f.name(), str(lib)) for f, lib in zip(fns, libs))


def compiled(fn: ca.Function, flags: tuple[str, ...] = ("-O1",), spent: list | None = None) -> ca.Function:
    """``fn`` as a compiled external Function with the same name, inputs and outputs. The compile's seconds go to
    ``compile_seconds()``, or (compiled_by_recipe) to ``spent``."""
    return ca.external(fn.name(), str(_library(fn, flags, spent)))


def _count_compile(started: float, spent: list) -> None:
    global _compile_s
    if spent:
        with _lock:
            _compile_s += time.perf_counter() - started


def build_library(lib: Path, write_source: Callable[[Path], Path], flags: Sequence[str] = (),
                  link: Sequence[str] = ()) -> None:
    """Compile the C file that ``write_source`` writes into the directory it is given into the shared library
    ``lib``, with the system compiler: ``flags`` before the source, ``link`` (libraries, linker options) after it.
    The build happens in a directory of its own beside ``lib`` and the library is moved into place whole, so a
    concurrent process never loads a half-written one and two that race each build their own.
    Raises RuntimeError with the compiler's message if it fails."""
    cc = compiler()
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        src = write_source(Path(tmp))
        out = Path(tmp) / lib.name
        res = subprocess.run([cc, "-shared", "-fPIC", *flags, "-o", str(out), str(src), *link],
                             capture_output=True, text=True)
        if res.returncode != 0:
            raise RuntimeError(f"compiling {lib.name} failed: {res.stderr.strip()[:2000]}")
        os.replace(out, lib)


def cached_c_library(prefix: str, source: str, flags: Sequence[str] = (), link: Sequence[str] = ()) -> Path:
    """The shared library of the C ``source`` in the cache (``prefix``_<hash of the source, compiler, flags and
    link options>.so), compiled first (build_library) if it is not there."""
    key = hashlib.sha256("\0".join((source, compiler(), *flags, "|", *link)).encode()).hexdigest()[:20]
    lib = cache_dir() / f"{prefix}_{key}.so"
    if not lib.exists():

        def write(tmp: Path) -> Path:
            (tmp / f"{prefix}.c").write_text(source)
            return tmp / f"{prefix}.c"

        build_library(lib, write, flags, link)
    return lib


def _library(fn: ca.Function, flags: tuple[str, ...], spent: list | None) -> Path:
    """The compiled library of ``fn`` in the cache, compiled first if it is not there."""
    global _compile_s
    cc = compiler()
    key = hashlib.sha256((fn.serialize() + "|" + cc + "|" + " ".join(flags)).encode()).hexdigest()[:20]
    name = fn.name()
    lib = cache_dir() / f"{name}_{key}.so"
    if not lib.exists():
        started = time.perf_counter()
        print(f"jog_prediction: compiling {name} ({fn.n_instructions()} instructions, {' '.join(flags)}; once, then "
              f"loaded from {cache_dir()})", file=sys.stderr, flush=True)

        def generate(tmp: Path) -> Path:
            # into the directory by prefix, not by changing the working directory: compiled_by_recipe runs two at a time
            gen = ca.CodeGenerator(f"{name}.c")
            gen.add(fn)
            gen.generate(str(tmp) + os.sep)
            return tmp / f"{name}.c"

        build_library(lib, generate, flags, ("-lm",))
        took = time.perf_counter() - started
        if spent is not None:
            spent.append(took)
        else:
            with _lock:
                _compile_s += took
        print(f"jog_prediction: compiled {name} in {took:.0f} s", file=sys.stderr, flush=True)
    return lib
