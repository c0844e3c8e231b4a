"""What a run says about the contact model's class: the relaxing branch's estimates against the
truth, and, under ``select``, which class the robot side chose over time and on what evidence.

**The branch** (``relaxation``): the final ``k_r`` and ``tau_r`` of the estimator
(:mod:`mmtele.estimation.relaxing`) against the scenario's first branch, with their deviations
and the share of contact ticks each was flagged identifiable. An object without a branch has
``k_r = 0``: the error of ``k_r`` is then in N/m, not a percentage of nothing.

**The choice** (``model_choice``): the share of contact ticks, from :data:`SETTLE_S` after the
first contact, on which each class was in use, the switches, and each class's evidence: the
median over the run's stretches of the share of the stretch's finger-force variation the class
predicted with its parameters frozen at the stretch's start (the ``evidence_*_hat`` columns,
written when a stretch closes). A stretch whose force barely varied says nothing about any model's
form: only stretches whose force's standard deviation is at least :data:`MEANINGFUL_NOISE` times
the finger-force sensor's noise count, and where none does the figure is "not meaningful".
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.analysis.source import RecordSource
from mmtele.estimation.selection import STRETCH
from mmtele.models.contact import CONTACT_HUNT_CROSSLEY, CONTACT_KELVIN_VOIGT, CONTACT_RELAXING
from mmtele.scenario import Scenario

CLASSES = {CONTACT_HUNT_CROSSLEY: "hunt_crossley", CONTACT_KELVIN_VOIGT: "kelvin_voigt",
           CONTACT_RELAXING: "relaxing"}
"""The classes ``select`` weighs, by the number each carries in ``model_hat`` and packets."""
EVIDENCE = {CONTACT_HUNT_CROSSLEY: "evidence_hc_hat", CONTACT_KELVIN_VOIGT: "evidence_kv_hat",
            CONTACT_RELAXING: "evidence_relax_hat"}
SETTLE_S = 5.0
"""The choice is judged from this long after the first contact: the first stretches' evidence
is the estimators' convergence, not the object's."""
MEANINGFUL_NOISE = 10.0
"""A stretch's evidence counts where its force's standard deviation is at least this many times
the sensor's noise."""
_NAMES = ("t", "x_filt", "F1_filt", "model_hat", "k_relax_hat", "tau_relax_hat",
          "k_relax_std_hat", "tau_relax_std_hat", "flex_flags_hat", *EVIDENCE.values())


def _columns(src: RecordSource) -> dict[str, NDArray[np.float64]]:
    parts = [blk for blk in src.blocks(_NAMES)]
    whole = np.concatenate(parts) if parts else np.zeros((0, len(_NAMES)))
    return {n: whole[:, i] for i, n in enumerate(_NAMES)}


def relaxation_metrics(c: dict[str, NDArray[np.float64]], sc: Scenario) -> dict[str, Any]:
    """The branch's final estimates, their deviations and flagged shares, against the truth."""
    k, tau = c["k_relax_hat"], c["tau_relax_hat"]
    fin = np.isfinite(k)
    if not fin.any():
        return {}
    i = int(np.flatnonzero(fin)[-1])
    relax = sc.object.contact.relax
    k_true = relax[0].k if relax else 0.0
    tau_true = relax[0].tau if relax else float("nan")
    # flagged while the relaxing class was in use (under select the branch is sent all along,
    # and a class never chosen was never in use: no share to give)
    selecting = bool(np.any(np.isfinite(c["model_hat"])))
    chosen = bool(np.any(c["model_hat"] == 2.0))
    in_use = fin & (c["model_hat"] == 2.0) if chosen else fin
    fl = c["flex_flags_hat"][in_use]
    flags: NDArray[np.int64] = fl[np.isfinite(fl)].astype(np.int64)
    never = selecting and not chosen
    out: dict[str, Any] = {
        "k_final": float(k[i]), "k_std": float(c["k_relax_std_hat"][i]), "k_true": k_true,
        "tau_final_s": float(tau[i]), "tau_std_s": float(c["tau_relax_std_hat"][i]),
        "tau_true_s": tau_true, "branches_true": len(relax),
        "k_identifiable_share": None if never else
        float(np.mean(flags >> 4 & 1)) if flags.size else 0.0,
        "tau_identifiable_share": None if never else
        float(np.mean(flags >> 5 & 1)) if flags.size else 0.0,
        "never_in_use": never,
    }
    if k_true > 0.0:
        out["k_error_pct"] = 100.0 * (out["k_final"] - k_true) / k_true
        out["tau_error_pct"] = 100.0 * (out["tau_final_s"] - tau_true) / tau_true
    else:
        out["k_error_N_per_m"] = out["k_final"]
    return out


def meaningful(c: dict[str, NDArray[np.float64]], a: int, r: int, noise_N: float) -> bool:
    """Whether the stretch of rows ``a`` to ``r`` says anything about a model's form: its finger
    force varied by at least :data:`MEANINGFUL_NOISE` times the sensor's noise [N]."""
    F = c["F1_filt"][a:r]
    F = F[np.isfinite(F)]
    return bool(F.size > 1 and float(np.std(F)) >= MEANINGFUL_NOISE * noise_N)


def stretches(c: dict[str, NDArray[np.float64]]) -> list[tuple[int, int]]:
    """The closed stretches as (first row, row it closed on): a closing is where an evidence
    column changes; its stretch is the :data:`STRETCH` contact rows before it."""
    ev = c[EVIDENCE[CONTACT_HUNT_CROSSLEY]]
    fin = np.isfinite(ev)
    change = np.flatnonzero(fin[1:] & (~fin[:-1] | (ev[1:] != ev[:-1]))) + 1
    contact = np.flatnonzero(np.isfinite(c["x_filt"]) & (c["x_filt"] > 0.0))
    out = []
    for r in change:
        upto = contact[contact < r]
        if upto.size >= STRETCH:
            out.append((int(upto[-STRETCH]), int(r)))
    return out


def choice_metrics(c: dict[str, NDArray[np.float64]], noise_N: float) -> dict[str, Any]:
    """The classes' shares of use and evidence, the switches; empty without ``select``."""
    model = c["model_hat"]
    if not np.isfinite(c[EVIDENCE[CONTACT_HUNT_CROSSLEY]]).any():
        return {}
    t = c["t"]
    contact = np.isfinite(c["x_filt"]) & (c["x_filt"] > 0.0)
    if not contact.any():
        return {"not_meaningful": "the fingers never touched the object"}
    t0 = float(t[np.flatnonzero(contact)[0]]) + SETTLE_S
    judged = contact & (t >= t0) & np.isfinite(model)
    shares = {name: float(np.mean(model[judged] == code)) if judged.any() else float("nan")
              for code, name in CLASSES.items()}
    fm = np.where(np.isfinite(model), model, -1.0)
    sw = np.flatnonzero(fm[1:] != fm[:-1]) + 1
    switches = [{"t_s": float(t[r]), "to": CLASSES.get(int(fm[r]), "none")}
                for r in sw if fm[r] >= 0 and fm[r - 1] >= 0]
    evidence: dict[str, Any] = {}
    counted = []
    closed = stretches(c)
    for a, r in closed:
        if meaningful(c, a, r, noise_N):
            counted.append(r)
    for code, name in CLASSES.items():
        ev = c[EVIDENCE[code]][counted] if counted else np.zeros(0)
        ev = ev[np.isfinite(ev)]
        evidence[name] = {"median": float(np.median(ev)) if ev.size else float("nan"),
                          "worst": float(np.min(ev)) if ev.size else float("nan")}
    out: dict[str, Any] = {
        "judged_from_s": t0, "chosen_share": shares,
        "final": CLASSES.get(int(fm[-1]), "none"), "switches": switches,
        "stretches": len(closed), "stretches_meaningful": len(counted),
        "evidence": evidence,
    }
    if not counted:
        out["not_meaningful"] = (f"no stretch's force varied by {MEANINGFUL_NOISE:g} times the "
                                 f"noise ({noise_N:.3g} N): the classes' evidence is noise")
    return out


def model_metrics(src: RecordSource, sc: Scenario, noise_N: float) -> dict[str, Any]:
    """``{"relaxation": ..., "model_choice": ...}``, each left out where the run has nothing of
    it (neither is read unless the run estimates a branch or the object has one)."""
    if sc.estimation.flexible.method not in ("relaxing", "select") \
            and not sc.object.contact.relax:
        return {}
    if not all(n in src.columns for n in _NAMES):
        return {}  # a recording from before the relaxing estimator
    c = _columns(src)
    out: dict[str, Any] = {}
    relax = relaxation_metrics(c, sc)
    if relax:
        out["relaxation"] = relax
    choice = choice_metrics(c, noise_N)
    if choice:
        out["model_choice"] = choice
    return out
