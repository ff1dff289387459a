"""A study: one of the thesis's result sets (config/studies/*.yaml) as a base task and named cases.

A study file::

    name: straight_stride_loads          # names the output directory DIR/<name>/ (the bag id rule)
    description: >-                       # what it reproduces, citing the thesis's figure numbers
      Straight jogging, one stride: no load, 40 lb and 80 lb backpack (thesis sec. 4.2, Figures 4.7-4.11).
    base_task: ../tasks/straight_stride.yaml   # relative to this file (or absolute)
    overrides: {}                         # optional: applied to every case first
    thesis_figures:                       # optional: which thesis figures each of our figures reproduces
      joint_torques: "4.7"
      grf: "4.8-4.10"
      joint_angles: "4.11"
    cases:
      - name: no_load                     # the case's task id: its bag is DIR/<study name>/<case name>/
        label: no load                    # optional: its name in the legends and the table
      - name: backpack_40lb
        label: 40 lb backpack
        overrides: {loads: {backpack_kg: 18.14}}
      - name: walk_2mps                   # optional expected_failure: the result is that this case has no
        expected_failure: >-              #   solution (jog-predict fails or runs out of time); the study passes
          beyond the model's strength     #   when it fails and does not when it solves (the result changed)

Overrides mean what ``jog-predict solve --set`` means: each leaf is one ``key=value`` with a dotted field
path as key (``loads.backpack_kg``), written as a nested mapping (``loads: {backpack_kg: 18.14}``) or with
the dotted key itself; a case's overrides apply after the study's. A value is passed on as the text one
would type after ``=`` (a YAML scalar; string fields take it as written).

What is checked here, on loading, is the study file itself: its keys, names, the override keys (each must be
a field of the task schema, jog_msgs_py/task.py) and that the values are scalars. Whether a case's task is
valid (a speed in range, ...) or solvable (a formulation the solver has) is the case's own outcome when it
runs: one bad case must not stop a study of several hour-long solves, and it fails with jog-predict's reason
naming the field. :meth:`Study.case_task` validates a case in-process for those who want to know earlier.

Errors are :class:`StudyError`, whose ``str`` is ``"<file>: <field>: <message>"`` with the field as a path
into the file (``cases[1].overrides.loads.backpak_kg``). No ROS, no solver import here.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import yaml

from jog_msgs_py.task import JogTask, TaskValidationError, load_task, read_task_source

from ..bag.writer import validate_bag_id

STUDY_KEYS = ("name", "description", "base_task", "overrides", "thesis_figures", "cases")
CASE_KEYS = ("name", "label", "overrides", "expected_failure")
# our figure files (analysis/figures.py save_figures) that a thesis figure number may be given for
FIGURE_KEYS = ("joint_torques", "joint_angles", "grf", "slices")
RESERVED_CASE_FIELDS = ("id",)  # the case's name is its task id: set by the runner, not by an override
MAX_TEXT = 4000  # a description longer than this is a mistake (a pasted chapter), not a description


class StudyError(ValueError):
    """A study file that cannot be read or does not follow the study schema.

    ``path``: the file, ``field``: where in it (``"cases[2].name"``; ``"<file>"`` for the file as a whole),
    ``message``: what is wrong."""

    def __init__(self, path: str | os.PathLike[str], field: str, message: str) -> None:
        self.path = str(path)
        self.field = field or "<file>"
        self.message = message
        super().__init__(f"{self.path}: {self.field}: {message}")

    def __reduce__(self):
        return (type(self), (self.path, self.field, self.message))


@dataclass(frozen=True)
class Case:
    """One solve of a study: the base task with the study's and then the case's overrides, id = name."""

    name: str
    label: str
    overrides: tuple[tuple[str, Any], ...]  # (dotted field path, scalar) of the case alone, in file order
    # Why this case is expected to have no solution ("" when it should solve): a negative result the study
    # reproduces. Such a case passes when its solve fails or times out, and fails the study when it solves.
    expected_failure: str = ""


@dataclass(frozen=True)
class Study:
    name: str
    description: str
    path: Path  # the study file
    base_task: Path  # absolute
    overrides: tuple[tuple[str, Any], ...]  # common to every case, applied first
    cases: tuple[Case, ...]
    thesis_figures: tuple[tuple[str, str], ...] = ()  # (our figure key, thesis figure numbers)

    def case(self, name: str) -> Case:
        for c in self.cases:
            if c.name == name:
                return c
        raise KeyError(f"study {self.name} has no case {name!r} (cases: {', '.join(c.name for c in self.cases)})")

    def case_overrides(self, case: Case) -> tuple[tuple[str, Any], ...]:
        """The study's overrides, then the case's (a key given in both: the case's value wins)."""
        merged = dict(self.overrides)
        merged.update(case.overrides)
        return tuple(merged.items())

    def set_arguments(self, case: Case) -> list[str]:
        """The case as ``jog-predict solve``'s ``--set key=value`` items, its id first."""
        return [f"id={case.name}"] + [f"{k}={override_text(v)}" for k, v in self.case_overrides(case)]

    def case_task(self, case: Case) -> JogTask:
        """The case's task, validated here (TaskValidationError naming the field); the runner does not need
        it, jog-predict validates again."""
        return load_task(self.base_task, self.set_arguments(case))

    def figure_reference(self, key: str) -> str | None:
        return dict(self.thesis_figures).get(key)


def override_text(value: Any) -> str:
    """The text after ``=`` that makes ``--set`` read back ``value`` (a YAML scalar of the study file)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"  # YAML's spelling: the task's range check then names the field
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)  # shortest text that reads back as the same float
    return str(value)  # a string: as typed, like --set key=text


# ---- reading the file ------------------------------------------------------------------------------------
class _DuplicateKey(Exception):
    def __init__(self, key: Any, line: int) -> None:
        super().__init__(key, line)
        self.key, self.line = key, line


class _StudyLoader(yaml.SafeLoader):
    """SafeLoader that refuses a key given twice in one mapping (a second case overriding the first
    silently is how a study ends up solving the wrong thing) and reads 1e-4 as a float (YAML 1.2), not a
    string, as the task loader does."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for k_node, _ in node.value:
            k = self.construct_object(k_node, deep=True)
            try:
                if k in seen:
                    raise _DuplicateKey(k, k_node.start_mark.line + 1)
                seen.add(k)
            except TypeError:
                pass  # an unhashable key: SafeLoader reports it
        return super().construct_mapping(node, deep=deep)


_StudyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def _read(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise StudyError(path, "<file>", "no such study file (nor a shipped study of that name: jog-study "
                                         "list)") from None
    except (OSError, UnicodeDecodeError) as e:
        raise StudyError(path, "<file>", f"cannot be read: {e}") from None
    try:
        return yaml.load(text, Loader=_StudyLoader)  # noqa: S506 - a SafeLoader subclass
    except _DuplicateKey as e:
        raise StudyError(path, str(e.key), f"given more than once (line {e.line})") from None
    except yaml.YAMLError as e:
        raise StudyError(path, "<file>", "invalid YAML: " + " ".join(str(e).split())) from None


@lru_cache(maxsize=1)
def _task_leaves() -> dict[str, str]:
    """Every field path a task has (``speed_mps``, ``loads.backpack_kg``, ...), with its group's fields listed
    for the error message; from the schema itself so that a new task field is a valid override at once."""
    defaults = JogTask(id="study").to_dict()
    leaves: dict[str, str] = {}
    for name, value in defaults.items():
        if isinstance(value, dict):
            for sub in value:
                leaves[f"{name}.{sub}"] = name
        else:
            leaves[name] = ""
    return leaves


def _describe(v: Any) -> str:
    if isinstance(v, Mapping):
        return "a mapping"
    if isinstance(v, (list, tuple)):
        return f"a list of {len(v)}"
    if v is None:
        return "null"
    return f"{type(v).__name__} {v!r}"[:120]


def _flatten_overrides(path: Path, where: str, raw: Any) -> tuple[tuple[str, Any], ...]:
    """``{loads: {backpack_kg: 18}, speed_mps: 2}`` -> ``(("loads.backpack_kg", 18), ("speed_mps", 2))``,
    each key a task field, each value a scalar."""
    if raw is None:
        return ()
    if not isinstance(raw, Mapping):
        raise StudyError(path, where, f"must be a mapping of task fields to values, got {_describe(raw)}")
    leaves = _task_leaves()
    out: dict[str, Any] = {}

    def walk(prefix: str, m: Mapping) -> None:
        for k, v in m.items():
            if not isinstance(k, str) or not k or any(not p for p in k.split(".")):
                raise StudyError(path, f"{where}.{prefix}{k}" if prefix else f"{where}.{k}",
                                 "a key must be a task field name")
            key = prefix + k
            if isinstance(v, Mapping):
                if key in leaves:
                    raise StudyError(path, f"{where}.{key}", f"is a single value, got {_describe(v)}")
                if not any(leaf.startswith(key + ".") for leaf in leaves):
                    raise StudyError(path, f"{where}.{key}", _unknown(key, leaves))
                walk(key + ".", v)
                continue
            if key in RESERVED_CASE_FIELDS:
                raise StudyError(path, f"{where}.{key}", "cannot be overridden: a case's name is its task id")
            if key not in leaves:
                group = sorted(leaf for leaf in leaves if leaf.startswith(key + "."))
                if group:
                    raise StudyError(path, f"{where}.{key}", f"is a group of fields ({', '.join(group)}): "
                                                             f"give one, e.g. {group[0]}: ...")
                raise StudyError(path, f"{where}.{key}", _unknown(key, leaves))
            if isinstance(v, (list, tuple, set)) or not isinstance(v, (str, int, float, bool, type(None))):
                raise StudyError(path, f"{where}.{key}", f"must be a single value (as after --set {key}=), "
                                                         f"got {_describe(v)}")
            if key in out:
                raise StudyError(path, f"{where}.{key}", "given more than once (nested and dotted)")
            out[key] = v

    walk("", raw)
    return tuple(out.items())


def _unknown(key: str, leaves: Mapping[str, str]) -> str:
    group = key.split(".")[0]
    known = sorted(leaf for leaf in leaves if leaf.startswith(group + "."))
    if not known:
        known = sorted({leaf.split(".")[0] for leaf in leaves} - set(RESERVED_CASE_FIELDS))
    return "not a task field (known: " + ", ".join(known) + "; see jog_msgs_py/task.py schema_table())"


def _name(path: Path, where: str, v: Any) -> str:
    if not isinstance(v, str):
        raise StudyError(path, where, f"must be a string, got {_describe(v)}")
    try:
        return validate_bag_id(v)
    except ValueError as e:
        text = str(e)
        raise StudyError(path, where, text[len("id: "):] if text.startswith("id: ") else text) from None


def _text(path: Path, where: str, v: Any, *, required: bool = True) -> str:
    if not isinstance(v, str) or (required and not v.strip()):
        raise StudyError(path, where, f"must be a non-empty string, got {_describe(v)}")
    if len(v) > MAX_TEXT:
        raise StudyError(path, where, f"is {len(v)} characters, at most {MAX_TEXT}")
    return " ".join(v.split())


def load_study(source: str | os.PathLike[str]) -> Study:
    """Read and check a study file (a path, or the name of a shipped study: config/studies/<name>.yaml)."""
    path = resolve_study_path(source)
    raw = _read(path)
    if not isinstance(raw, Mapping):
        raise StudyError(path, "<file>", f"a study file must hold a mapping, got {_describe(raw)}")
    for k in raw:
        if k not in STUDY_KEYS:
            raise StudyError(path, str(k), f"unknown key (known: {', '.join(STUDY_KEYS)})")
    for k in ("name", "description", "base_task", "cases"):
        if k not in raw:
            raise StudyError(path, k, "required key missing")
    name = _name(path, "name", raw["name"])
    description = _text(path, "description", raw["description"])

    base = raw["base_task"]
    if not isinstance(base, str) or not base.strip():
        raise StudyError(path, "base_task", f"must be a path to a task file, got {_describe(base)}")
    base_path = Path(base) if os.path.isabs(base) else (path.parent / base)
    base_path = base_path.resolve()
    if not base_path.is_file():
        raise StudyError(path, "base_task", f"no task file at {base_path} (relative paths start at the study "
                                            "file's directory)")
    try:
        read_task_source(str(base_path))  # parses: a broken base file is the study's error, not every case's
    except TaskValidationError as e:
        raise StudyError(path, "base_task", f"{base_path}: {e}") from None

    common = _flatten_overrides(path, "overrides", raw.get("overrides"))

    figures_raw = raw.get("thesis_figures") or {}
    if not isinstance(figures_raw, Mapping):
        raise StudyError(path, "thesis_figures", f"must be a mapping, got {_describe(figures_raw)}")
    figures = []
    for k, v in figures_raw.items():
        if k not in FIGURE_KEYS:
            raise StudyError(path, f"thesis_figures.{k}", f"unknown figure (known: {', '.join(FIGURE_KEYS)})")
        if not isinstance(v, str) or not v.strip():
            # 4.10 written as a number reads 4.1: the numbers must be quoted
            raise StudyError(path, f"thesis_figures.{k}", f"must be a quoted string of thesis figure numbers "
                                                          f"(e.g. \"4.10\"), got {_describe(v)}")
        figures.append((k, v.strip()))

    cases_raw = raw["cases"]
    if not isinstance(cases_raw, list) or not cases_raw:
        raise StudyError(path, "cases", f"must be a non-empty list of cases, got {_describe(cases_raw)}")
    cases: list[Case] = []
    for i, c in enumerate(cases_raw):
        where = f"cases[{i}]"
        if not isinstance(c, Mapping):
            raise StudyError(path, where, f"must be a mapping (name, label, overrides, expected_failure), got {_describe(c)}")
        for k in c:
            if k not in CASE_KEYS:
                raise StudyError(path, f"{where}.{k}", f"unknown key (known: {', '.join(CASE_KEYS)})")
        if "name" not in c:
            raise StudyError(path, f"{where}.name", "required key missing")
        cname = _name(path, f"{where}.name", c["name"])
        label = _text(path, f"{where}.label", c["label"]) if c.get("label") is not None else cname
        for j, other in enumerate(cases):
            if other.name == cname:
                raise StudyError(path, f"{where}.name", f"{cname!r} is also the name of cases[{j}] "
                                                        "(a case's name is its bag's directory)")
            if other.label == label:
                raise StudyError(path, f"{where}.label", f"{label!r} is also the label of cases[{j}] "
                                                         "(the legends would not tell them apart)")
        expected = _text(path, f"{where}.expected_failure", c["expected_failure"]) \
            if c.get("expected_failure") is not None else ""
        cases.append(Case(name=cname, label=label,
                          overrides=_flatten_overrides(path, f"{where}.overrides", c.get("overrides")),
                          expected_failure=expected))
    return Study(name=name, description=description, path=path, base_task=base_path, overrides=common,
                 cases=tuple(cases), thesis_figures=tuple(figures))


# ---- the shipped studies ---------------------------------------------------------------------------------
def studies_dir() -> Path:
    """config/studies/ of the checkout or the installed package."""
    from ..resources import config_path

    return config_path("studies")


def resolve_study_path(source: str | os.PathLike[str]) -> Path:
    """A study file's path: ``source`` itself when it is a file (or looks like a path), else the shipped
    study of that name."""
    p = Path(source)
    if p.is_file() or p.suffix in (".yaml", ".yml") or len(p.parts) > 1:
        return p
    try:
        shipped = studies_dir() / f"{source}.yaml"
    except FileNotFoundError:
        return p
    return shipped if shipped.is_file() else p


def shipped_studies() -> list[Path]:
    return sorted(studies_dir().glob("*.yaml"))


__all__ = ["Case", "FIGURE_KEYS", "Study", "StudyError", "load_study", "override_text", "resolve_study_path",
           "shipped_studies", "studies_dir"]
