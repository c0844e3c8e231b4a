"""Loading scenarios: typed, validated descriptions of one run, from YAML.

Values with physical units may be written as plain SI numbers or as strings with units
(:mod:`mmtele.units`). A file may start from another with ``base: NAME`` and state only what
differs; mappings merge key by key and lists are replaced whole. ``--set key.sub=value``
overrides one key; a duration shorter than the protocol cuts it, with a warning that says what
it cut. Keys of an earlier release (:data:`KEY_ALIASES`) still load, with a FutureWarning."""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from mmtele.errors import ScenarioError
from mmtele.scenario.schema import Scenario
from mmtele.units import Time


def scenario_dirs() -> list[Path]:
    """Where scenario names are looked up, in order."""
    dirs = []
    env = os.environ.get("MMTELE_SCENARIOS")
    if env:
        dirs.append(Path(env))
    dirs.append(Path.cwd() / "scenarios")
    # the shipped scenarios: package data of an installed wheel; in a clone, a link to the
    # repository's scenarios/
    dirs.append(Path(__file__).resolve().parents[1] / "scenarios")
    seen: list[Path] = []
    for d in dirs:
        if d not in seen:
            seen.append(d)
    return seen


def find_scenario(name_or_path: str | Path) -> Path:
    """Resolve a scenario name (``paper``) or a path (``my.yaml``) to a file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ScenarioError(f"scenario file {str(p)!r} does not exist")
        return p
    for d in scenario_dirs():
        for suffix in (".yaml", ".yml"):
            candidate = d / f"{name_or_path}{suffix}"
            if candidate.is_file():
                return candidate
    names = ", ".join(sorted(list_scenarios())) or "none found"
    raise ScenarioError(f"no scenario named {str(name_or_path)!r} (known: {names})")


def list_scenarios() -> dict[str, Path]:
    """Every scenario found, by name."""
    found: dict[str, Path] = {}
    for d in scenario_dirs():
        if d.is_dir():
            for f in sorted(d.glob("*.y*ml")):
                found.setdefault(f.stem, f)
    return found


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` onto ``base``, mapping by mapping; an empty mapping clears the base's."""
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and v and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {str(path)!r}: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"scenario {str(path)!r} is not UTF-8 text (byte {exc.start} is "
                            f"0x{exc.object[exc.start]:02x}): is it a scenario file?") from None
    data = parse_yaml(text, f"scenario {str(path)!r}")
    if data is None:
        raise ScenarioError(f"scenario {str(path)!r} is empty: give at least a 'base' or a key "
                            "(an empty file would silently run the defaults)")
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario {str(path)!r} must be a mapping of keys, "
                            f"got a {type(data).__name__}")
    return data


MAX_YAML_DEPTH = 64
"""The deepest nesting a scenario's YAML may have (a scenario needs five levels)."""


def parse_yaml(text: str, what: str) -> Any:
    """YAML text (a scenario, a ``--set`` value, the scenario a recording carries), refused with
    :class:`ScenarioError` naming ``what`` if it is not YAML or nests deeper than
    :data:`MAX_YAML_DEPTH` (which would exhaust the parser's recursion)."""
    depth = deepest = 0
    for ch in text:  # a bound on the nesting before the recursive parser sees it
        if ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(depth - 1, 0)
    if deepest > MAX_YAML_DEPTH or text.count("\n") > 1_000_000:
        raise ScenarioError(f"{what} nests deeper than {MAX_YAML_DEPTH} levels, or is too long")
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScenarioError(f"{what} is not valid YAML{where}") from None
    except RecursionError:
        raise ScenarioError(f"{what} nests deeper than the YAML parser can follow") from None


#: scenario keys of an earlier release -> their names now (the master/slave rename). A file, a
#: mapping or an override that uses an old key still loads, with a one-line FutureWarning.
KEY_ALIASES: dict[str, str] = {"master": "operator_side"}


def unalias(data: dict[str, Any], source: str) -> dict[str, Any]:
    """``data`` with every top-level key of :data:`KEY_ALIASES` under its new name."""
    for old, new in KEY_ALIASES.items():
        if old not in data:
            continue
        if new in data:
            raise ScenarioError(f"scenario {source}: '{old}' is the old name of '{new}'; "
                                "give one of them")
        warnings.warn(f"scenario {source}: key '{old}' is now '{new}' (the old name is "
                      "accepted for now)", FutureWarning, stacklevel=3)
        data = {(new if k == old else k): v for k, v in data.items()}
    return data


def _resolve(path: Path, depth: int = 0) -> dict[str, Any]:
    if depth > 8:
        raise ScenarioError(f"scenario {str(path)!r}: 'base' chain is too deep (a cycle?)")
    data = unalias(_read_yaml(path), repr(str(path)))
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ScenarioError(f"scenario {str(path)!r}: 'base' must be a scenario name")
    base_path = find_scenario(base) if not (path.parent / f"{base}.yaml").is_file() \
        else path.parent / f"{base}.yaml"
    return _merge(_drop_stale_views(_resolve(base_path, depth + 1), data), data)


def _drop_stale_views(base: dict[str, Any], child: dict[str, Any]) -> dict[str, Any]:
    """The base's magnified views of a sub-model's windows belong to those windows: a child (a
    derived file, or an override) that gives new windows and no views of its own gets the
    default views of its windows, not the base's."""
    analysis = child.get("analysis")
    if not isinstance(analysis, dict) or not isinstance(base.get("analysis"), dict):
        return base
    out = dict(base)
    out["analysis"] = dict(base["analysis"])
    for kind in ("inertial", "flexible"):
        if f"{kind}_windows" in analysis and f"{kind}_views" not in analysis:
            out["analysis"].pop(f"{kind}_views", None)
    return out


def _format_errors(source: str, exc: ValidationError) -> str:
    lines = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"])
        if err["type"] == "extra_forbidden":
            parent_loc = err["loc"][:-1]
            lines.append(f"{loc}: unknown key '{err['loc'][-1]}'"
                         + (f" in '{'.'.join(map(str, parent_loc))}'" if parent_loc else ""))
            continue
        msg = err["msg"].removeprefix("Value error, ")
        got = err.get("input")
        shown = "" if isinstance(got, dict | list) or got is None else f" (got {got!r})"
        lines.append(f"{loc}: {msg}{shown}" if loc else f"{msg}{shown}")
    return f"scenario {source}: " + "; ".join(lines)


def scenario_from_dict(data: dict[str, Any], source: str = "<dict>") -> Scenario:
    """Validate a mapping into a :class:`Scenario`, raising :class:`ScenarioError`."""
    if isinstance(data, dict):
        data = unalias(data, source)
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_format_errors(source, exc)) from None


def set_override(data: dict[str, Any], assignment: str) -> dict[str, Any]:
    """Apply ``key.sub=value`` (value parsed as YAML) to a scenario mapping.

    The value replaces the key's whole value, mappings included: ``analysis.inertial_windows={}``
    empties them.
    """
    if "=" not in assignment:
        raise ScenarioError(f"override {assignment!r} must look like key.sub=value")
    key, raw = assignment.split("=", 1)
    value = parse_yaml(raw, f"override {assignment[:60]!r}: value")
    parts = key.strip().split(".")
    if parts[0] in KEY_ALIASES:
        warnings.warn(f"override {key.strip()!r}: '{parts[0]}' is now "
                      f"'{KEY_ALIASES[parts[0]]}'", FutureWarning, stacklevel=3)
        parts[0] = KEY_ALIASES[parts[0]]
    out = _merge(data, {})
    if parts[0] == "analysis" and len(parts) == 2 and parts[1].endswith("_windows"):
        out = _drop_stale_views(out, {"analysis": {parts[1]: value}})
    node = out
    for part in parts[:-1]:
        child = node.get(part)
        node[part] = dict(child) if isinstance(child, dict) else {}
        node = node[part]
    node[parts[-1]] = value
    return out


def load_scenario(name_or_path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Load, merge with its ``base``, apply ``overrides`` and validate a scenario."""
    path = find_scenario(name_or_path)
    base = _resolve(path)
    base.setdefault("name", path.stem)
    data = base
    for assignment in overrides or []:
        data = set_override(data, assignment)
    try:
        return scenario_from_dict(data, source=repr(str(path)))
    except ScenarioError:
        durations = [o for o in overrides or [] if o.split("=", 1)[0].strip() == "duration"]
        if not durations:
            raise
        others = base
        for assignment in overrides or []:
            if assignment not in durations:
                others = set_override(others, assignment)
        shorter = _shortened(others, durations[-1])
        if shorter is None:
            raise
        return shorter


def _shortened(data: dict[str, Any], duration: str) -> Scenario | None:
    """With ``--set duration=T`` shorter than the scenario's protocol: the protocol of ``data``
    (the scenario with every other override) cut at ``T`` (segments shortened or dropped,
    windows clipped or dropped, later changes dropped), and a warning that says what was cut.
    None if the scenario is invalid for another reason."""
    from pydantic import TypeAdapter

    try:
        full = Scenario.model_validate(data)
        T = float(TypeAdapter(Time).validate_python(
            parse_yaml(duration.split("=", 1)[1], "duration")))
    except (ValidationError, ValueError):
        return None
    if not 0.0 < T < full.duration:
        return None
    d = full.model_dump(mode="json")
    cut: list[str] = []
    for label in ("motion", "grip"):
        kept = []
        for i, seg in enumerate(d["operator"][label]):
            if seg["start"] >= T:
                cut.append(f"operator.{label}[{i}] dropped")
                continue
            if seg["start"] + seg["duration"] > T:
                seg["duration"] = T - seg["start"]
                cut.append(f"operator.{label}[{i}] ends at {T:g} s")
            kept.append(seg)
        d["operator"][label] = kept
    for label in ("inertial_windows", "flexible_windows", "inertial_views", "flexible_views"):
        for wname, (a, b) in list(d["analysis"][label].items()):
            if a >= T:
                del d["analysis"][label][wname]
                cut.append(f"analysis.{label}.{wname} dropped")
            elif b > T:
                d["analysis"][label][wname] = [a, T]
                cut.append(f"analysis.{label}.{wname} ends at {T:g} s")
    changes = [c for c in d["object"]["changes"] if c["at"] < T]
    if len(changes) < len(d["object"]["changes"]):
        cut.append("object.changes after it dropped")
    d["object"]["changes"] = changes
    d["duration"] = T
    try:
        sc = Scenario.model_validate(d)
    except ValidationError:
        return None
    warnings.warn(f"duration {T:g} s is shorter than {full.name}'s protocol "
                  f"({full.duration:g} s): {'; '.join(cut)}", stacklevel=3)
    return sc
