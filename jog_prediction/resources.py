"""Where the package's data files are, in a source checkout and in an installed (pip or colcon) package.

The same relative paths (``config/...``, ``data/...``) are used everywhere: in the checkout they are at the
repository root, in an install they are under ``share/jog_prediction/``.
"""
from __future__ import annotations

import copy
import os
import sys
import threading
from pathlib import Path
from typing import Any, Callable

PACKAGE_NAME = "jog_prediction"


def _candidates() -> list[Path]:
    roots: list[Path] = []
    checkout = Path(__file__).resolve().parents[1]
    if (checkout / "package.xml").is_file():
        roots.append(checkout)
    try:  # colcon / ament install
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            roots.append(Path(get_package_share_directory(PACKAGE_NAME)))
        except (PackageNotFoundError, ValueError, KeyError, OSError):
            pass
    except ImportError:
        pass
    roots.append(Path(sys.prefix) / "share" / PACKAGE_NAME)  # pip install into a venv
    return roots


def share_path(relative: str | os.PathLike[str]) -> Path:
    """Absolute path of a packaged data file, e.g. ``share_path("config/joint_limits.yaml")``."""
    tried = []
    for root in _candidates():
        p = root / relative
        if p.exists():
            return p
        tried.append(str(p))
    raise FileNotFoundError(f"{relative} not found in the jog_prediction package; looked at: {', '.join(tried)}")


def config_path(name: str) -> Path:
    return share_path(Path("config") / name)


def data_path(name: str) -> Path:
    return share_path(Path("data") / name)


# Parsed configuration files by (path, mtime, size): each problem build reads config/solver.yaml and the torque
# and strength tables, and parsing them was ~0.15 s of a build that a request to the node waits for. An edited
# file is read again.
_PARSED: dict[tuple[str, str, int, int], Any] = {}
_PARSED_LOCK = threading.Lock()


def read_parsed(path: str | os.PathLike[str], parse: Callable[[Any], Any], kind: str) -> Any:
    """``parse(open file)`` of ``path``, from a cache while the file is unchanged; a fresh deep copy each call
    (callers may change what they get). ``kind`` names the parser (one file may be read by two)."""
    st = os.stat(path)
    key = (kind, str(Path(path).resolve()), st.st_mtime_ns, st.st_size)
    with _PARSED_LOCK:
        hit = key in _PARSED
        data = _PARSED.get(key)
    if not hit:
        with open(path, encoding="utf-8") as fh:
            data = parse(fh)
        with _PARSED_LOCK:
            if len(_PARSED) > 32:
                _PARSED.clear()
            _PARSED[key] = data
    return copy.deepcopy(data)
