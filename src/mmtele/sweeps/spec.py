"""A sweep spec: a base scenario, fixed overrides, axes over any scenario key, zipped axes and
seeds; and the runs it makes.

.. code-block:: yaml

    name: delay-and-method
    base: teleop                       # a scenario name or file
    set: {duration: 20 s}              # every run's overrides
    axes:                              # the product of these
      channel.forward.delay: {from: 0 ms, to: 200 ms, num: 5}
      estimation.flexible.method: [gauss_newton, rls]
    zip:                               # each group varies together (same length)
      - {object.mass: [200 g, 305 g, 1 kg], object.contact.K: [5e4, 8e4, 2e5]}
    seeds: 4                           # seeds 0..3 (or a list)

**Cases** are named variants that a grid cannot express, each its own base and overrides
(``cases: {held: {base: paper}, squeezed: {base: paper-squeeze, set: {...}}}``); they are a
swept key of their own, ``case``, crossed with the axes. **Parts** are sweeps of their own in
one spec, each with its own axes, cases, seeds and task (the top level's ``base``, ``set``,
``seeds`` and ``task`` are their defaults); their runs go to the cluster together, and their
name is the swept key ``part``. A **task** says what a run computes: ``metrics`` (the default:
``metrics.json``, as ``mmtele run`` writes it) or one of the studies' own
(:data:`mmtele.sweeps.tasks.TASKS`).

An axis is a list of values, or a range ``{from, to, num}`` whose ends carry the same kind of
unit (``0 ms`` to ``2 s``); a range's values are written with the SI unit of that kind, so a key
of another kind refuses them by name. Every run's scenario is built and validated before
anything runs: an unknown key, a bad unit, a value out of range or an empty axis is a
:class:`SweepError` naming the spec and the key.

A run is keyed by the SHA-256 of its resolved scenario (as JSON), its task and mmtele's version
(:attr:`Run.key`): the same run in another sweep, or the same sweep again, has the same key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    model_validator,
)

from mmtele.backends.registry import robot_kind
from mmtele.errors import MmteleError, ScenarioError
from mmtele.units import _QUANTITY, UNITS


class SweepError(MmteleError):
    """A sweep spec that cannot be run, or a sweep that cannot go on."""


class Range(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)

    start: float | str = Field(alias="from")
    stop: float | str = Field(alias="to")
    num: int = Field(ge=1, le=100_000)


def _axis_kind(value: Any) -> str:
    return "range" if isinstance(value, dict | Range) else "list"


Axis = Annotated[Annotated[list[Any], Tag("list")] | Annotated[Range, Tag("range")],
                 Discriminator(_axis_kind)]
"""An axis: a list of values, or a range (a mapping); an error names the kind it was written
as, not the other."""

MAX_RUNS = 10_000
"""The most runs a spec makes unless it says more (``max_runs``, or ``mmtele sweep
--max-runs``): counted from the lengths of its cases, axes and seeds before any run is
validated, so a spec of a million runs is refused at once rather than validated for hours."""

NAME = r"^[A-Za-z0-9_][A-Za-z0-9_. -]*$"
RESERVED = ("case", "part", "seed")
"""Swept keys a spec sets itself: a case's name, a part's name, the seed."""


def _check_seeds(s: int | list[int] | None) -> None:
    if isinstance(s, int) and not 1 <= s <= 100_000:
        raise ValueError(f"seeds: {s} must be 1 to 100000 (or a list of seeds)")
    if isinstance(s, list) and (not s or min(s) < 0 or len(set(s)) != len(s)):
        raise ValueError("seeds: a list of distinct seeds >= 0, not empty")


def _check_task(task: str | None) -> None:
    from mmtele.sweeps.tasks import TASKS

    if task is not None and task not in TASKS:
        raise ValueError(f"task: {task!r} is not one of {', '.join(TASKS)}")


def _check_keys(axes: dict[str, Any], zipped: list[dict[str, Any]]) -> None:
    for key in [*axes, *(k for g in zipped for k in g)]:
        if key in RESERVED:
            raise ValueError(f"{key!r} is a swept key the spec sets itself (cases, parts, "
                             f"seeds), not an axis")


class Case(BaseModel):
    """A named variant: its own base scenario (default: its part's) and overrides."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    base: str | None = Field(None, min_length=1)
    set: dict[str, Any] = {}


class Part(BaseModel):
    """A sweep of its own inside a spec (see the module's docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1, max_length=100, pattern=NAME)
    base: str | None = Field(None, min_length=1)
    set: dict[str, Any] = {}
    axes: dict[str, Axis] = {}
    zip: list[dict[str, Axis]] = []
    cases: dict[str, Case] = {}
    seeds: int | list[int] | None = None
    task: str | None = None

    @model_validator(mode="after")
    def _valid(self) -> Part:
        _check_seeds(self.seeds)
        _check_task(self.task)
        _check_keys(self.axes, self.zip)
        return self


class SweepSpec(BaseModel):
    """The spec as written (see the module's docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
    base: str | None = Field(None, min_length=1)
    description: str = ""
    set: dict[str, Any] = {}
    axes: dict[str, Axis] = {}
    zip: list[dict[str, Axis]] = []
    cases: dict[str, Case] = {}
    parts: list[Part] = []
    seeds: int | list[int] = Field(1)
    task: str = "metrics"
    max_runs: int = Field(MAX_RUNS, ge=1, description="the most runs this spec may make")

    @model_validator(mode="after")
    def _valid(self) -> SweepSpec:
        _check_seeds(self.seeds)
        _check_task(self.task)
        _check_keys(self.axes, self.zip)
        if self.parts and (self.axes or self.zip or self.cases):
            raise ValueError("a spec with parts sweeps in its parts: axes, zip and cases "
                             "belong to each part")
        names = [p.name for p in self.parts]
        if len(set(names)) != len(names):
            raise ValueError(f"parts: two parts have one name ({names})")
        parts: list[Part | SweepSpec] = [*self.parts] or [self]
        for part in parts:
            bases = [c.base for c in part.cases.values()] or [None]
            if any((b or part.base or self.base) is None for b in bases):
                raise ValueError("base: a run has no base scenario (set base at the top, in "
                                 "its part or in its case)")
        return self

    @property
    def seed_list(self) -> list[int]:
        return _seed_list(self.seeds)


def _seed_list(seeds: int | list[int]) -> list[int]:
    return list(range(seeds)) if isinstance(seeds, int) else list(seeds)


def _kind_of(unit: str, where: str) -> str:
    kinds = [k for k, table in UNITS.items() if unit in table]
    if not kinds:
        raise SweepError(f"{where}: {unit!r} is not a unit mmtele knows")
    return kinds[0]


def _si(value: float | str, where: str) -> tuple[float, str | None]:
    """``value`` in SI and its kind (None: a plain number)."""
    if isinstance(value, bool):
        raise SweepError(f"{where}: a range's ends are numbers, not {value!r}")
    if isinstance(value, int | float):
        return float(value), None
    m = _QUANTITY.match(value)
    if m is None:
        raise SweepError(f"{where}: {value!r} is not a number with a unit")
    number, unit = float(m.group(1)), m.group(2)
    if not unit:
        return number, None
    kind = _kind_of(unit, where)
    return number * UNITS[kind][unit], kind


def axis_values(key: str, axis: list[Any] | Range, where: str) -> list[Any]:
    """The values an axis takes, as scenario values (a range's in its kind's SI unit)."""
    if isinstance(axis, list):
        if not axis:
            raise SweepError(f"{where}: axis {key} is empty")
        return list(axis)
    a, ka = _si(axis.start, f"{where}: {key}.from")
    b, kb = _si(axis.stop, f"{where}: {key}.to")
    if ka != kb and None not in (ka, kb):
        raise SweepError(f"{where}: {key} runs from a {ka} to a {kb}")
    kind = ka or kb
    values = np.linspace(a, b, axis.num)
    if kind is None:
        return [float(v) for v in values]
    unit = next(iter(UNITS[kind]))
    return [f"{float(v)!r} {unit}" for v in values]


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its swept values (key -> value as written), seed, overrides, key."""

    index: int
    values: dict[str, Any]  # with ``part`` and ``case`` where the spec has them
    seed: int
    overrides: tuple[str, ...]
    key: str
    scenario: dict[str, Any]  # the resolved scenario, JSON-able
    task: str = "metrics"


def _override(key: str, value: Any) -> str:
    text = value if isinstance(value, str) else json.dumps(value)
    return f"{key}={text}"


def shipped_specs() -> dict[str, Path]:
    """The sweep specs that come with mmtele (``mmtele/sweeps/specs/``), by name."""
    from importlib import resources

    root = Path(str(resources.files("mmtele.sweeps").joinpath("specs")))
    return {p.stem: p for p in sorted(root.glob("*.yaml"))}


def find_spec(given: str) -> Path:
    """A spec file: ``given`` if it is a file, else the shipped spec of that name (so
    ``mmtele sweep delay-methods`` works from any directory, after ``pip install``)."""
    path = Path(given)
    if path.is_file() or path.suffix or len(path.parts) > 1:
        return path
    shipped = shipped_specs()
    if given in shipped:
        return shipped[given]
    raise SweepError(f"no sweep spec {given!r}: give a YAML file, or one of the shipped "
                     f"specs ({', '.join(shipped) or 'none found'})")


def load_spec(path: Path) -> SweepSpec:
    """Read and validate a spec file (raises :class:`SweepError` in one line)."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SweepError(f"cannot read sweep spec {str(path)!r}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise SweepError(f"sweep spec {str(path)!r} is not UTF-8 text") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SweepError(f"sweep spec {str(path)!r} is not valid YAML: "
                         f"{str(exc).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise SweepError(f"sweep spec {str(path)!r} must be a mapping")
    data.setdefault("name", path.stem)
    return spec_from_dict(data, f"sweep spec {str(path)!r}")


def spec_from_dict(data: dict[str, Any], where: str) -> SweepSpec:
    """A spec from its parsed YAML (raises :class:`SweepError` in one line)."""
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as exc:
        e = exc.errors()[0]
        loc = ".".join(str(p) for p in e["loc"])
        raise SweepError(f"{where}: {loc}: {e['msg']}") from None


def _grid(part: Part | SweepSpec, where: str) -> list[list[dict[str, Any]]]:
    """The groups whose product is the part's runs: cases, then axes, then zipped groups."""
    groups: list[list[dict[str, Any]]] = []
    if part.cases:
        groups.append([{"case": name} for name in part.cases])
    for key, axis in part.axes.items():
        groups.append([{key: v} for v in axis_values(key, axis, where)])
    for i, group in enumerate(part.zip):
        cols = {k: axis_values(k, a, f"{where}: zip[{i}]") for k, a in group.items()}
        lengths = {len(v) for v in cols.values()}
        if not cols or len(lengths) != 1:
            raise SweepError(f"{where}: zip[{i}]'s axes must have one length, got "
                             f"{ {k: len(v) for k, v in cols.items()} }")
        n = lengths.pop()
        groups.append([{k: v[j] for k, v in cols.items()} for j in range(n)])
    return groups


def engine_version(dist: str) -> str:
    """The installed version of the distribution ``dist``, or ``"absent"``."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "absent"


def _axis_length(axis: list[Any] | Range) -> int:
    return axis.num if isinstance(axis, Range) else len(axis)


def count_runs(spec: SweepSpec) -> int:
    """How many runs ``spec`` makes, from its lengths alone (nothing validated): per part, its
    cases times each axis times each zipped group times its seeds."""
    total = 0
    parts: list[Part | SweepSpec] = [*spec.parts] or [spec]
    for part in parts:
        n = max(1, len(part.cases))
        for axis in part.axes.values():
            n *= _axis_length(axis)
        for group in part.zip:
            n *= max((_axis_length(a) for a in group.values()), default=1)
        seeds = part.seeds if part.seeds is not None else spec.seeds
        total += n * (seeds if isinstance(seeds, int) else len(seeds))
    return total


def expand(spec: SweepSpec, where: str = "sweep") -> list[Run]:
    """Every run of ``spec``, each scenario built and validated (raises :class:`SweepError` for
    the first that is not, and at once for a spec above its ``max_runs``)."""
    from mmtele import __version__
    from mmtele.scenario import load_scenario

    n = count_runs(spec)
    if n > spec.max_runs:
        raise SweepError(f"{where}: {n:,} runs is more than the {spec.max_runs:,} a spec may "
                         f"make unless it says so: set max_runs: {n} in the spec, or pass "
                         f"--max-runs {n}")

    runs: list[Run] = []
    seen: dict[str, int] = {}
    parts: list[Part | SweepSpec] = [*spec.parts] or [spec]
    for part in parts:
        in_part = where if part is spec else f"{where}: part {part.name}"
        fixed = {**spec.set, **part.set} if part is not spec else dict(spec.set)
        task = (part.task if isinstance(part, Part) else None) or spec.task
        seeds = _seed_list(part.seeds if part.seeds is not None else spec.seeds)
        groups = _grid(part, in_part)
        for combo in itertools.product(*groups) if groups else [()]:
            values: dict[str, Any] = {"part": part.name} if part is not spec else {}
            for chunk in combo:
                values.update(chunk)
            case = part.cases.get(values.get("case", ""), Case())
            base = case.base or part.base or spec.base
            assert base is not None  # the spec's validator saw to it
            swept = {k: v for k, v in values.items() if k not in RESERVED}
            for seed in seeds:
                overrides = (*(_override(k, v) for k, v in {**fixed, **case.set}.items()),
                             *(_override(k, v) for k, v in swept.items()), f"seed={seed}")
                try:
                    sc = load_scenario(base, list(overrides))
                except ScenarioError as exc:
                    raise SweepError(f"{in_part}: run {values or ''} seed {seed}: "
                                     f"{exc}") from None
                resolved = sc.model_dump(mode="json")
                keyed = {"scenario": resolved, "task": task, "mmtele": __version__}
                engine = robot_kind(sc).engine
                if engine is not None:  # its figures change with the engine's version
                    keyed["engine"] = engine_version(engine)
                blob = json.dumps(keyed, sort_keys=True)
                key = hashlib.sha256(blob.encode()).hexdigest()[:20]
                if key in seen:
                    raise SweepError(f"{in_part}: runs {seen[key]} and {len(runs)} are the "
                                     f"same scenario and task ({values}, seed {seed})")
                seen[key] = len(runs)
                runs.append(Run(len(runs), dict(values), seed, overrides, key, resolved, task))
    return runs


__all__ = ["Case", "Part", "Run", "SweepError", "SweepSpec", "axis_values", "engine_version",
           "expand", "find_spec", "load_spec", "shipped_specs", "spec_from_dict"]
