"""Which part of a delay-study run's force error is there without delay and which the delay adds.

A run at zero round trip has no delay to blame: its error against the robot's measured force is
what the architecture's coupling and, for MMT, its model class and estimate make. The delay's
part is the rest: the error at each longer round trip less the zero-delay one. The model class's
own part shows where the same loop ran twice with only the class changed: the ``relaxing`` part
(MMT estimating Hunt-Crossley on a relaxing block) against ``relaxing-select`` (MMT choosing the
class by evidence), at the same round trip.

Every figure here is a difference of two metrics of the study's own runs
(:func:`mmtele.analysis.teleop.teleop_metrics`), and every sentence of :func:`sentences` is
written from these figures; where a metric is missing (NaN, or no zero-delay run) nothing is
said of it.
"""

from __future__ import annotations

import math
from typing import Any

OBJECTS = {"clean": "the thesis block, clean link", "impaired": "the thesis block, impaired link",
           "relaxing": "the relaxing block, MMT estimating Hunt-Crossley",
           "relaxing-select": "the relaxing block, MMT choosing the class by evidence",
           "mujoco": "a flexcomp block on the MuJoCo Panda"}
"""What each part of the study holds, for the report and its sentences."""

def part_rtts(archs: dict[str, dict[str, Any]]) -> list[str]:
    """The round trips [ms] a part ran, as keys of its rows, in order."""
    keys = {k for rows in archs.values() for k in rows}
    return sorted(keys, key=float)



PORTS = {"grip": "grip_error_meas_pct", "hand": "hand_error_meas_pct"}
"""The error each split is of: against the robot's measured force, which both engines have."""
NAMES = {"mmt": "MMT", "dfr": "direct force reflection", "wave": "wave variables",
         "tdpa": "TDPA"}


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)


def split(rows: dict[str, dict[str, Any]], key: str) -> dict[str, Any] | None:
    """The error ``key`` [%] of an architecture's runs (``rows`` by round trip [ms]) split into
    its zero-delay value and the most any delay added to it (None: no finite zero-delay run, or
    no other)."""
    zero = rows.get("0")
    if zero is None or not _finite(zero.get(key)):
        return None
    others = [(float(r), float(row[key])) for r, row in rows.items()
              if r != "0" and _finite(row.get(key))]
    if not others:
        return None
    rtt, worst = max(others, key=lambda o: o[1])
    return {"at_zero_pct": float(zero[key]), "worst_pct": worst, "worst_rtt_ms": rtt,
            "delay_adds_points": worst - float(zero[key]),
            "stable_everywhere": all(bool(row["stable"]) for row in rows.values())}


def class_effect(sweep: dict[str, dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """MMT's errors on the relaxing block with the Hunt-Crossley class against the class chosen
    by evidence, per round trip both parts ran: against the true object and against the measured
    force, and the difference (the class's part) in points."""
    hc = sweep.get("relaxing", {}).get("mmt", {})
    sel = sweep.get("relaxing-select", {}).get("mmt", {})
    out: dict[str, Any] = {}
    for rtt in sorted(set(hc) & set(sel), key=float):
        row: dict[str, Any] = {}
        for port in ("grip", "hand"):
            for against, key in (("true", f"{port}_error_pct"), ("measured", PORTS[port])):
                for window, a_row, b_row in (("", hc[rtt], sel[rtt]),
                                             ("_second_half", hc[rtt].get("second_half", {}),
                                              sel[rtt].get("second_half", {}))):
                    a, b = a_row.get(key), b_row.get(key)
                    if _finite(a) and _finite(b):
                        row[f"{port}_{against}{window}"] = {
                            "hunt_crossley_pct": float(a), "selected_pct": float(b),
                            "class_points": float(a) - float(b)}
        out[rtt] = row
    return out


def attribution(results: dict[str, Any]) -> dict[str, Any]:
    """Per part and architecture, each port's :func:`split`; and the :func:`class_effect`."""
    per = {cond: {arch: {port: split(rows, key) for port, key in PORTS.items()}
                  for arch, rows in archs.items()}
           for cond, archs in results["sweep"].items()}
    return {"by_part": per, "model_class": class_effect(results["sweep"])}


def _arch_sentence(arch: str, port: str, s: dict[str, Any]) -> str:
    name = NAMES.get(arch, arch)
    where = f"{s['worst_rtt_ms']:g} ms"
    if s["delay_adds_points"] <= 0.0:
        delay = (f"no delay raises it (at most {s['worst_pct']:.1f} %, at {where})")
    else:
        delay = (f"the delay adds up to {s['delay_adds_points']:.1f} points "
                 f"({s['worst_pct']:.1f} % at {where})")
    return (f"{name}: the {port} force is {s['at_zero_pct']:.1f} % off the measured one at zero "
            f"delay, which no delay explains; {delay}")


def _class_sentence(rtt: str, row: dict[str, Any]) -> str | None:
    """The model class's part at one round trip, over the study's window and the second half,
    against the true object (or the measured force where there is no truth)."""
    against = "true" if "grip_true" in row else "measured"
    whole, late = row.get(f"grip_{against}"), row.get(f"grip_{against}_second_half")
    if whole is None:
        return None
    obj = "the true object's" if against == "true" else "the measured one"

    def verdict(g: dict[str, Any]) -> str:
        if g["class_points"] > 0.0:
            return f"the class accounts for {g['class_points']:.1f} points"
        return f"the class chosen by evidence is {-g['class_points']:.1f} points further off"

    text = (f"The relaxing block at {rtt} ms round trip: MMT's finger force is "
            f"{whole['hunt_crossley_pct']:.1f} % off {obj} with the Hunt-Crossley class and "
            f"{whole['selected_pct']:.1f} % with the class chosen by evidence ({verdict(whole)})")
    if late is not None:
        text += (f"; over the run's second half {late['hunt_crossley_pct']:.1f} % and "
                 f"{late['selected_pct']:.1f} % ({verdict(late)})")
    return text + "."


FADED_NOTE = 0.1
"""A run whose force was faded for this share of the window or more is named, with why."""


def _faded_sentences(results: dict[str, Any], objects: dict[str, str]) -> list[str]:
    """The runs whose operator felt less than the whole force for a tenth of the window or
    more, with the parameter packets the operator side refused (a model it held, then faded)."""
    out = []
    for cond, archs in results["sweep"].items():
        for arch, rows in archs.items():
            for rtt, row in rows.items():
                f = row.get("faded_fraction")
                if _finite(f) and f >= FADED_NOTE:
                    refused = row.get("params_refused") or {}
                    why = ("; it refused parameter packets (" + ", ".join(
                        f"{reason}: {n}" for reason, n in refused.items()) + ")"
                        if arch == "mmt" and refused else "")
                    out.append(f"{objects.get(cond, cond)}, {NAMES.get(arch, arch)} at {rtt} ms: "
                               f"the operator side faded the force for {100 * f:.0f} % of the "
                               f"window{why}.")
    return out


GRIPPED_NOTE = 0.9
"""A run whose object was in the grip for less than this share of the window is named."""


def _object_sentences(results: dict[str, Any], objects: dict[str, str]) -> list[str]:
    """What the operator's grip did to the object, per part and architecture: the round trips
    at which a robot-side reflex tripped (with the largest finger force measured), and those at
    which the object was out of the grip for a tenth of the window or more."""
    out = []
    for cond, archs in results["sweep"].items():
        for arch, rows in archs.items():
            name = f"{objects.get(cond, cond)}, {NAMES.get(arch, arch)}"
            tripped: dict[str, list[str]] = {}
            for rtt, row in rows.items():
                reflex = (row.get("safety") or {}).get("reflex", "none")
                if reflex != "none":
                    tripped.setdefault(reflex, []).append(rtt)
            for reflex, rtts in tripped.items():
                f = max(float(rows[r]["object_force_max_N"]) for r in rtts)
                out.append(f"{name}: the robot side's {reflex.replace('_', '-')} reflex tripped "
                           f"at {', '.join(rtts)} ms (largest finger force {f:.1f} N) and opened "
                           "the grip.")
            loose = [(r, row["object_gripped_fraction"]) for r, row in rows.items()
                     if _finite(row.get("object_gripped_fraction"))
                     and row["object_gripped_fraction"] < GRIPPED_NOTE]
            if loose:
                out.append(f"{name}: the object was in the grip for only " + ", ".join(
                    f"{100 * g:.0f} % at {r} ms" for r, g in loose) + " of the window.")
    return out


def _reference_sentences(results: dict[str, Any], objects: dict[str, str]) -> list[str]:
    """Per part whose runs carry a batch reference (an engine of its own): how much of the
    finger force's variation the Hunt-Crossley class explains at best, over its runs."""
    out = []
    for cond, archs in results["sweep"].items():
        refs = [row["reference"] for rows in archs.values() for row in rows.values()
                if isinstance(row.get("reference"), dict)
                and _finite(row["reference"].get("explained_pct"))]
        if not refs:
            continue
        ex = [float(r["explained_pct"]) for r in refs]
        rms = [float(r["rms_N"]) for r in refs]
        out.append(f"{objects.get(cond, cond)}: the Hunt-Crossley reference fitted to each "
                   f"run's true finger force explains {min(ex):.1f}-{max(ex):.1f} % of its "
                   f"variation (residual {min(rms):.2f}-{max(rms):.2f} N RMS, over "
                   f"{len(refs)} runs that held the object): that residual is the model "
                   "class's, and no Hunt-Crossley estimate and no delay removes it.")
    return out


LAG_FLAT = 1.0
"""Points within which an error against the true object counts as not growing with delay."""


def _lag_sentences(results: dict[str, Any], objects: dict[str, str]) -> list[str]:
    """Per part, MMT's grip error against the true object at the device's state against its
    error against the measured force, over the delays: where the first stays flat while the
    second grows, what grows is the robot's lag behind the operator, not the rendered model."""
    out = []
    for cond, archs in results["sweep"].items():
        rows = archs.get("mmt")
        if not rows:
            continue
        env = [float(r["grip_error_pct"]) for r in rows.values()
               if _finite(r.get("grip_error_pct"))]
        meas = split(rows, PORTS["grip"])
        if len(env) < len(rows) or meas is None:
            continue
        if max(env) - min(env) <= LAG_FLAT and meas["delay_adds_points"] > LAG_FLAT:
            out.append(f"{objects.get(cond, cond)}, MMT: against the true object at the "
                       f"device's own state its grip error stays within {min(env):.1f}-"
                       f"{max(env):.1f} % at every delay, while against the robot's measured "
                       f"force it grows from {meas['at_zero_pct']:.1f} % to "
                       f"{meas['worst_pct']:.1f} %: what grows is the robot's lag behind the "
                       "operator, not the rendered model.")
    return out


def grip_sentences(results: dict[str, Any], objects: dict[str, str]) -> list[str]:
    """The report's statements of what the operator felt less of and what the grip did to the
    object, each from the run's own metrics."""
    return _faded_sentences(results, objects) + _object_sentences(results, objects)


def sentences(results: dict[str, Any], objects: dict[str, str],
              splits: bool = True) -> list[str]:
    """The report's statements of the split, one per part, architecture and port (``splits``;
    the report gives them as a table), then the model class's part at each round trip, the
    references' and the robot's lag; each from the figures of :func:`attribution`."""
    att = results.get("attribution") or attribution(results)
    out = []
    for cond, archs in (att["by_part"] if splits else {}).items():
        for arch, ports in archs.items():
            for port, s in ports.items():
                if s is not None:
                    out.append(f"{objects.get(cond, cond)}, {_arch_sentence(arch, port, s)}.")
    for rtt, row in att["model_class"].items():
        said = _class_sentence(rtt, row)
        if said:
            out.append(said)
    out += _reference_sentences(results, objects) + _lag_sentences(results, objects)
    return out


__all__ = ["NAMES", "OBJECTS", "PORTS", "attribution", "class_effect", "grip_sentences",
           "part_rtts", "sentences", "split"]
