"""Two conventions a recording from another rig may not share with mmtele, and the checks that
warn when its data contradict the ones chosen.

mmtele's conventions (``docs/runtime.md``, "Your own recording"):

- **the wrist force is the force on the object** (``--wrist-force object``), ``F = m (a - g)``:
  at rest it points up, ``+m |g|`` along z. A sensor that reports the load on the hand reads the
  opposite (``--wrist-force hand``): the replay negates it.
- **finger 1 (the finger-force sensor) sits on the +y side** of the closing axis
  (``--finger-side plus-y``). The object's shift under acceleration along y then unloads finger 1 by
  ``m a_y / 2``, which the robust estimators take out of the finger force
  (``shift_compensation``). With the sensor on the -y side (``--finger-side minus-y``) the replay
  mirrors the recording's y axis (position, velocity, wrist force), so that the finger sits on
  +y; the report's y axis is then the mirrored one. With the side wrong, the compensation
  doubles the shift's error instead of removing it.

The checks, on the inputs after the conventions are applied:

- the wrist force along z at rest (speed below 5 mm/s, past any support phase) must be positive;
- the finger force's response to the acceleration along y, fitted by least squares beside the
  width (so that squeezing does not confound it), must be negative; a positive slope more than
  four standard errors from zero says the finger sits on the other side.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from mmtele.seam import S_F1, S_F_WRIST, S_P, S_V, S_W

WRIST_FORCE: tuple[str, ...] = ("object", "hand")
FINGER_SIDE: tuple[str, ...] = ("plus-y", "minus-y")


def apply_conventions(y: NDArray[np.float64], wrist_force: str, finger_side: str
                      ) -> NDArray[np.float64]:
    """The inputs ``y`` (N, N_SENSOR) in mmtele's conventions (a copy if anything changes)."""
    if wrist_force not in WRIST_FORCE or finger_side not in FINGER_SIDE:
        raise ValueError(f"wrist_force must be one of {WRIST_FORCE}, finger_side one of "
                         f"{FINGER_SIDE}")
    if wrist_force == "object" and finger_side == "plus-y":
        return y
    y = y.copy()
    if wrist_force == "hand":
        y[:, S_F_WRIST:S_F_WRIST + 3] *= -1.0
    if finger_side == "minus-y":
        for ch in (S_P + 1, S_V + 1, S_F_WRIST + 1):
            y[:, ch] *= -1.0
    return y


def check_conventions(y: NDArray[np.float64], dt: float, start: int = 0) -> list[str]:
    """Warnings, one sentence each, where the inputs ``y`` (already in mmtele's conventions,
    from tick ``start``) contradict them; empty if they agree or cannot tell."""
    out: list[str] = []
    y = y[start:]
    speed = np.linalg.norm(y[:, S_V:S_V + 3], axis=1)
    rest = np.isfinite(speed) & (speed < 0.005) & np.isfinite(y[:, S_F_WRIST + 2])
    if rest.sum() >= 100:
        fz = y[rest, S_F_WRIST + 2]
        mean, sem = float(np.mean(fz)), float(np.std(fz) / np.sqrt(fz.size))
        if mean < -max(4.0 * sem, 0.05):
            out.append(f"the wrist force along z averages {mean:.3f} N at rest, where the force "
                       "on the object, m (a - g), points up: is it the load on the hand? "
                       "(--wrist-force hand)")
    slope = _shift_slope(y, dt)
    if slope is not None and slope[0] > 4.0 * slope[1]:
        out.append(f"the finger force rises with the acceleration along +y ({slope[0]:.3f} "
                   f"+- {slope[1]:.3f} N per m/s^2), where a finger on the +y side is "
                   "unloaded by it: does the finger-force sensor sit on the -y side? "
                   "(--finger-side minus-y)")
    return out


def _shift_slope(y: NDArray[np.float64], dt: float) -> tuple[float, float] | None:
    """Least-squares slope of the finger force on the acceleration along y, beside a constant
    and the width, on 20 ms means (the acceleration from the velocity's difference); and its
    standard error. None where the acceleration does not vary."""
    step = max(1, int(round(0.02 / dt)))
    n = y.shape[0] // step
    if n < 50:
        return None
    blocks = y[:n * step].reshape(n, step, -1)
    with np.errstate(invalid="ignore"):
        mean = np.nanmean(blocks, axis=1)
    a_y = np.gradient(mean[:, S_V + 1], step * dt)
    X = np.column_stack([np.ones(n), mean[:, S_W], a_y])
    F = mean[:, S_F1]
    ok = np.isfinite(X).all(axis=1) & np.isfinite(F) & (F > 0.0)
    if ok.sum() < 50 or np.std(a_y[ok]) < 0.05:
        return None
    X, F = X[ok], F[ok]
    coef, *_ = np.linalg.lstsq(X, F, rcond=None)
    resid = F - X @ coef
    dof = max(1, X.shape[0] - X.shape[1])
    cov = np.linalg.pinv(X.T @ X) * float(resid @ resid) / dof
    return float(coef[2]), float(np.sqrt(max(cov[2, 2], 0.0)))


__all__ = ["FINGER_SIDE", "WRIST_FORCE", "apply_conventions", "check_conventions"]
