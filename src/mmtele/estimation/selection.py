"""The contact model chosen online by evidence: out-of-sample prediction of the next stretch, with
hysteresis.

Every candidate class (Hunt-Crossley, Kelvin-Voigt, the relaxing contact) is estimated over the
same samples. At the start of each stretch of :data:`STRETCH` contact samples the caller freezes
each class's parameters; over the stretch each frozen model predicts the finger force from the
measured penetration alone, and its squared errors are summed::

    SSE_c = sum (F - F_hat_c,frozen)^2           over the stretch
    E_c   = 1 - SSE_c / sum (F - mean F)^2        the share of the stretch's variation it followed
    L_c  <- lam_s L_c + (1 - lam_s) ln(SSE_c + n sigma^2)     the score, over the last stretches

``L_c`` is an average of each stretch's Gaussian log predictive likelihood (``-n/2 ln(SSE/n)``
up to constants and the factor ``-n/2``; Dawid 1984's prequential evidence), so that
differences between classes are log-likelihood ratios per stretch: one stretch in which a class
failed badly (an estimator still converging from its initial guess, the first seconds of a
squeeze) counts as one bad stretch, not as an error that outweighs the next twenty. An average of
the squared errors themselves did: in the first run of the hold-and-release case the
first second's errors, while every estimator converged from the thesis's guess, made
Kelvin-Voigt the choice on a held grip and kept the relaxing contact out for 18 s after the
squeeze had shown it. ``n sigma^2`` (``sigma^2`` the residual's variance) is the squared error
of a perfect prediction: where every class predicts to the noise the scores tie.

A model fitted to the noise of the stretch before predicts the next one badly, one that has the
object's form predicts it as well as it fits: a class with more parameters wins only where they
predict. This is the idea of :mod:`mmtele.analysis.validation` (hold-out prediction of the next
stretch, Stone 1974's cross-validation in its sequential form), run online.

**Hysteresis.** The class in use (the incumbent, Hunt-Crossley at the start) holds through the
first :data:`WARMUP` stretches, which are not scored, and then until the best-scoring
challenger's score stays below the incumbent's by ``ln(1 / (1 - MARGIN))`` (its squared errors a
fifth smaller, in the geometric mean) and it predicts each stretch itself with a fifth less
squared error, for :data:`STREAK` stretches in a row. The second condition keeps one stretch in
which the incumbent failed badly, followed by stretches that tie, from handing the choice to
a class that was never better again (the average alone remembers such a stretch for ten).
Where the classes predict alike (a held grip: every class fits one operating point) nothing
changes, so the choice does not flicker on noise, and a simpler class does not displace the
incumbent by predicting no worse.

State (the ``sel`` array, :func:`select_state`; layout ``SEL_*`` then three rows of
``n_classes``): the samples in the stretch, its sums of ``F`` and ``F^2``, the incumbent, the
challenger and its streak, the stretches closed; per class the stretch's ``SSE``, the score
``L`` and the last stretch's ``E``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

STRETCH = 1000
"""Contact samples per stretch: 1 s at 1 kHz."""
LAM_S = 0.8
"""The score's forgetting per stretch: about five stretches' memory."""
MARGIN = 0.2
"""A challenger must predict with a fifth less squared error than the incumbent."""
WARMUP = 5
"""Stretches of contact before the scores start: the estimators converging from their initial
guesses."""
STREAK = 3
"""... for this many stretches in a row."""
SEL_N, SEL_SUM, SEL_SUM2, SEL_CHOSEN, SEL_CHALLENGER, SEL_STREAK, SEL_CLOSED, SEL_HEAD = range(8)


def select_state(n_classes: int, incumbent: int) -> NDArray[np.float64]:
    """A fresh selection over ``n_classes`` classes, ``incumbent`` in use, no evidence yet (the
    last stretch's shares NaN)."""
    sel = np.zeros(SEL_HEAD + 3 * n_classes)
    sel[SEL_CHOSEN] = incumbent
    sel[SEL_CHALLENGER] = -1
    sel[SEL_HEAD + 2 * n_classes:] = np.nan
    return sel


@njit(cache=True)
def select_classes(sel: NDArray[np.float64]) -> int:
    """How many classes the selection weighs."""
    return (sel.shape[0] - SEL_HEAD) // 3


@njit(cache=True)
def select_evidence(sel: NDArray[np.float64], c: int) -> float:
    """Class ``c``'s share of the last closed stretch's force variation it predicted, frozen
    (NaN before the first stretch closes)."""
    return sel[SEL_HEAD + 2 * select_classes(sel) + c]


@njit(cache=True)
def select_add(sel: NDArray[np.float64], F: float, f_hat: NDArray[np.float64],
               s2: float) -> bool:
    """Add one contact sample: the measured force ``F`` [N] and each class's frozen prediction
    ``f_hat`` (n_classes,) [N], with ``s2`` [N^2] the residual's variance. Returns True when the
    sample closed a stretch (the caller then freezes every class's parameters afresh); a sample
    with any value not finite is skipped."""
    nc = select_classes(sel)
    if not math.isfinite(F):
        return False
    for c in range(nc):
        if not math.isfinite(f_hat[c]):
            return False
    sel[SEL_N] += 1.0
    sel[SEL_SUM] += F
    sel[SEL_SUM2] += F * F
    for c in range(nc):
        e = F - f_hat[c]
        sel[SEL_HEAD + c] += e * e  # SSE_c over the stretch
    if sel[SEL_N] < STRETCH:
        return False
    _close(sel, nc, STRETCH * s2 if s2 > 0.0 and math.isfinite(s2) else 0.0)
    return True


@njit(cache=True)
def _close(sel: NDArray[np.float64], nc: int, floor: float) -> None:
    """Close the stretch: each class's share and score (``floor`` [N^2] the squared error of
    a prediction to the noise), then the hysteresis."""
    n = sel[SEL_N]
    sst = sel[SEL_SUM2] - sel[SEL_SUM] * sel[SEL_SUM] / n  # sum (F - mean F)^2
    scored = sel[SEL_CLOSED] >= WARMUP
    first = sel[SEL_CLOSED] == WARMUP
    inc = int(sel[SEL_CHOSEN])
    best = 0
    sse_inc = sel[SEL_HEAD + inc]
    ahead = np.zeros(nc, dtype=np.bool_)  # who predicted this stretch itself a fifth better
    for c in range(nc):
        sse = sel[SEL_HEAD + c]
        ahead[c] = sse + floor < (1.0 - MARGIN) * (sse_inc + floor)
        sel[SEL_HEAD + 2 * nc + c] = 1.0 - sse / sst if sst > 0.0 else np.nan  # E_c
        ll = math.log(sse + floor + 1e-300)
        at = SEL_HEAD + nc + c
        if first:
            sel[at] = ll  # the scores start from the first scored stretch
        elif scored:
            sel[at] = LAM_S * sel[at] + (1.0 - LAM_S) * ll  # L_c
        if sel[at] < sel[SEL_HEAD + nc + best]:
            best = c
        sel[SEL_HEAD + c] = 0.0
    sel[SEL_N] = 0.0
    sel[SEL_SUM] = 0.0
    sel[SEL_SUM2] = 0.0
    sel[SEL_CLOSED] += 1.0
    if not scored:
        return
    if best != inc and ahead[best] and sel[SEL_HEAD + nc + best] < sel[SEL_HEAD + nc + inc] + \
            math.log(1.0 - MARGIN):
        if int(sel[SEL_CHALLENGER]) == best:
            sel[SEL_STREAK] += 1.0
        else:
            sel[SEL_CHALLENGER] = best
            sel[SEL_STREAK] = 1.0
        if sel[SEL_STREAK] >= STREAK:
            sel[SEL_CHOSEN] = best  # the evidence has held: switch
            sel[SEL_CHALLENGER] = -1.0
            sel[SEL_STREAK] = 0.0
    else:
        sel[SEL_CHALLENGER] = -1.0
        sel[SEL_STREAK] = 0.0


@njit(cache=True)
def select_chosen(sel: NDArray[np.float64]) -> int:
    """The class in use."""
    return int(sel[SEL_CHOSEN])
