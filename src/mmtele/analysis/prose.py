"""The sentences a report and the console write about a run, each from a finding.

Every function here returns plain-text sentences built only from
:class:`~mmtele.analysis.claims.Finding` verdicts and the figures they rest on, each sentence
naming its figure; where a finding is ``unknown`` nothing is said, where it is ``borderline`` the
sentence says so. The report escapes and wraps them; the console wraps them. Physics is explained
only where the finding it explains holds (the ridge of ``ln K + n ln x`` only for a held grip).
"""

from __future__ import annotations

from typing import Any

from mmtele.analysis.claims import BY_ID, finding, reference_name, windows


def _band(w: str) -> str:
    return f"the {w} band" if w in ("fast", "slow") else f"window {w}"


def front(metrics: dict[str, Any]) -> str:
    """Which estimators drove the operator side, and which ran beside, recorded only."""
    e = metrics.get("estimators", {})
    s = (f"The operator side rendered from the estimators in front: flexible "
         f"{e.get('flexible')}, inertial {e.get('inertial')}.")
    b = (metrics.get("beside") or {}).get("estimators")
    if b:
        s += (f" The set beside (flexible {b['flexible']}, inertial {b['inertial']}) ran over "
              "the same samples; its parameters were recorded, never sent.")
    return s


def grip(metrics: dict[str, Any]) -> tuple[str, str]:
    """``(verdict, sentence)`` of whether the grip was squeezed, from the penetration's
    excitation in the data (not from the scenario)."""
    f = finding(metrics, "grip_squeezed")
    c = BY_ID["grip_squeezed"]
    if f.value is None:
        return "unknown", ""
    v = f"The penetration the flexible estimator saw spanned {f.value:.3g} mm (1st to 99th " \
        "percentile)"
    if f.yes:
        return "squeezed", f"{v}: the grip was squeezed (from {c.yes:g} mm)."
    if f.no:
        return "held", f"{v}: the grip was held (below {c.no:g} mm)."
    return "borderline", (f"{v}, between a held grip (below {c.no:g} mm) and a squeeze (from "
                          f"{c.yes:g} mm): borderline excitation.")


def follows(metrics: dict[str, Any], section: str, label: str) -> list[str]:
    """Per window, whether the estimate follows the measured force's variation."""
    out = []
    c = BY_ID["follows"]
    for w in windows(metrics, section):
        f = finding(metrics, "follows", section=section, window=w)
        if f.value is None:
            continue
        if f.yes:
            out.append(f"In {_band(w)} the {label} estimate follows {f.value:.1f} % of the "
                       "measured force's variation.")
        elif f.no:
            out.append(f"In {_band(w)} the {label} estimate does not follow the measured "
                       f"force's variation ({f.value:.1f} %, below {c.no:g} %).")
        else:
            out.append(f"In {_band(w)} the {label} estimate follows {f.value:.1f} % of the "
                       f"measured force's variation, only in part (between {c.no:g} and "
                       f"{c.yes:g} %).")
    return out


def parameters(metrics: dict[str, Any]) -> list[str]:
    """Whether the final K, B, n lie near their truth or reference, and converged."""
    ref = reference_name(metrics)
    flex = metrics.get("flexible", {})
    frac = flex.get("identifiable_fraction") or {}
    out = []
    for p in ("K", "n", "B"):
        f = finding(metrics, "near_truth", p=p)
        if f.value is None:
            continue
        e = flex[f"{p}_final_error_pct"]
        conv = finding(metrics, "converged", p=p)
        how = "near" if f.yes else "not near"
        s = f"Final {p} = {flex[f'{p}_final']:.4g} lies {e:+.1f} % from {ref}: {how} it"
        s += (f" (within {BY_ID['near_truth'].yes:g} %)" if f.yes else
              f" (past {BY_ID['near_truth'].no:g} %)")
        if conv.yes:
            s += f"; it converged {conv.value:.2f} s after the excitation began"
        elif conv.no:
            s += "; it did not converge"
        if p in frac:
            s += f"; reported identifiable {100 * frac[p]:.0f} % of the ticks"
        out.append(s + ".")
    return out


def mass_convergence(metrics: dict[str, Any]) -> list[str]:
    """What the mass's convergence time means for this run (0.00 s: within the band from the
    motion's first tick)."""
    conv = (metrics.get("inertial", {}).get("x") or {}).get("mass_convergence_s")
    if not (isinstance(conv, float) and conv == conv and metrics.get("has_truth", True)):
        return []
    if conv == 0.0:
        return ["The mass estimate (x) was within 5 % of the truth from the motion's first tick "
                "to the end (its convergence time, 0.00 s)."]
    return [f"The mass estimate (x) stayed within 5 % of the truth from {conv:.2f} s after the "
            "motion began to the end."]


def inertial(metrics: dict[str, Any]) -> list[str]:
    """The mass against the truth, and whether the estimate is closer to the true force."""
    out = mass_convergence(metrics)
    for w in windows(metrics, "inertial.x"):
        m = finding(metrics, "mass_near_truth", window=w)
        if m.value is not None:
            out.append(f"In {_band(w)} the mass estimate (x) lies {m.value:.2f} % from the truth "
                       "on average" + (", near it." if m.yes else ", far from it." if m.no
                                       else ", borderline."))
        c = finding(metrics, "closer_to_true", window=w)
        sec = metrics["inertial"]["x"][w]
        if c.value is not None and c.yes:
            out.append(f"There the estimate is closer to the true force "
                       f"({sec['mean_error_vs_true_pct']:.2f} %) than to the measured one "
                       f"({sec['mean_error_vs_measured_pct']:.2f} %): the remaining error "
                       "against the measurement is its noise.")
        elif c.value is not None:
            out.append(f"There the estimate is not closer to the true force "
                       f"({sec['mean_error_vs_true_pct']:.2f} %) than to the measured one "
                       f"({sec['mean_error_vs_measured_pct']:.2f} %).")
    return out


def held_grip_physics(metrics: dict[str, Any], method: str) -> list[str]:
    """Why a contact model of a held grip cannot follow the finger force, said only where the
    data show a held grip and the estimate does not follow."""
    verdict, _ = grip(metrics)
    if verdict != "held":
        return []
    lost = [w for w in windows(metrics, "flexible")
            if finding(metrics, "follows", section="flexible", window=w).no]
    out = ["With the penetration constant, ln K and n ln x cannot be told apart: a fit moves "
           "K and n along the ridge ln K + n ln x = ln F."]
    if lost:
        out.append("The finger force still varies (the object shifts between the fingers under "
                   "acceleration); a contact model of a constant penetration cannot produce that "
                   "variation, which is why it is not followed in "
                   + " and ".join(_band(w) for w in lost) + ".")
    if method != "thesis":
        frac = (metrics.get("flexible", {}).get("identifiable_fraction") or {})
        if frac:
            out.append(f"The {method} estimator reports K identifiable "
                       f"{100 * frac.get('K', 0.0):.0f} % and n {100 * frac.get('n', 0.0):.0f} "
                       "% of the ticks.")
    return out


def felt(metrics: dict[str, Any]) -> list[str]:
    """What the operator felt: the finger force rendered against the measured one, and the
    share of the held ticks with nothing rendered."""
    fm = metrics.get("felt")
    if not fm:
        return []
    if not fm.get("operator_side_recorded", True):
        return ["This record has no operator side (a replay, or one side's own record): what an "
                "operator felt is not known from it."]
    out = []
    c = BY_ID["felt_follows"]
    for w, r in (fm.get("finger") or {}).items():
        f = finding(metrics, "felt_follows", window=w)
        if f.value is None:
            out.append(f"In {_band(w)} the share of the measured finger force's variation the "
                       "operator felt is not meaningful (error "
                       f"{r.get('error_rms_N', float('nan')):.3g} N RMS against a variation of "
                       f"{r.get('variation_rms_N', float('nan')):.3g} N).")
            continue
        verb = ("felt" if f.yes else "did not feel" if f.no else "felt in part")
        extra = []
        true = r.get("followed_vs_true_at_lag_pct")
        if isinstance(true, float) and true == true:
            extra.append(f"{true:.1f} % of the simulator's true finger force, without the "
                         "sensor's noise")
        alone = r.get("contact_only_followed_at_lag_pct")
        if isinstance(alone, float) and alone == alone:
            extra.append(f"the contact model alone, without the shift load, {alone:.1f} %")
        ceiling = r.get("noise_ceiling_pct")
        limited = (not f.yes and isinstance(ceiling, float) and ceiling == ceiling
                   and ceiling < c.yes)
        tail = f" ({'; '.join(extra)})" if extra else ""
        if limited:
            out.append(f"In {_band(w)} the sensor's noise caps what its reading can show: the "
                       f"operator's finger force followed {f.value:.1f} % of the measured "
                       f"variation at a lead of {1e3 * r['lag_s']:.0f} ms, of at most "
                       f"{ceiling:.1f} % that the declared noise leaves{tail}.")
            continue
        if not f.yes:
            extra.insert(0, f"{c.yes:g} % counts as felt")
            tail = f" ({'; '.join(extra)})"
        out.append(f"In {_band(w)} the operator {verb} the measured finger force's variation: "
                   f"{f.value:.1f} % followed at a lead of {1e3 * r['lag_s']:.0f} ms" + tail
                   + ".")
    z = finding(metrics, "felt_nothing")
    if z.value is not None:
        if z.yes:
            out.append(f"The operator felt no finger force for {100 * z.value:.1f} % of the "
                       "ticks the robot held the object.")
        elif z.no:
            last = fm.get("finger_zero_last_s")
            out.append("The operator felt a finger force whenever the robot held the object "
                       f"(none rendered on {100 * z.value:.2f} % of those ticks"
                       + (f", the last at {last:.3f} s" if isinstance(last, float)
                          and last == last else "") + ").")
    return out


__all__ = ["felt", "follows", "front", "grip", "held_grip_physics", "inertial",
           "mass_convergence", "parameters"]
