"""The phases of a recording, found in its data: contact onset, lift-off and first motion.

A recording from a rig has no scenario clock: where the grasp, the lift and the motion begin is
read from the measurements themselves (the robot side's inputs on the tick grid,
:data:`~mmtele.seam.N_SENSOR` channels):

- **contact onset**: the finger force rises out of its noise floor (the first 200 ms, which must
  be free of contact) by ``max(CONTACT_FORCE, 8 sigma)``; the onset is the last tick before that
  rise at which the force was still within 2 sigma of the floor, and the grip width there is the
  object's width ``w0`` (what a user would otherwise measure with calipers). A recording whose
  first 200 ms already carry force (median above ``CONTACT_FORCE``) starts in contact: it has no
  onset, and ``w0`` must come from the configuration.
- **lift-off**: after the onset, the end effector has risen ``LIFT`` above its height at the
  onset. Before it the object rests on its support, and the wrist feels the support's reaction,
  not ``m (a - g)``: the inertial estimator starts there, so that it never learns from the
  support phase, while the flexible one starts at the onset, so that it sees the closing ramp,
  the only penetration a held grip's recording sweeps.
- **first motion**: the end effector's speed first exceeds ``MOTION_SPEED`` (after the lift, if
  any, has come to rest): where mass convergence is measured from.

Thresholds are module constants, in SI units, and the report names each phase it found.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.seam import S_F1, S_P, S_V, S_W

FLOOR_S = 0.2
"""Length [s] of the stretch at the start that sets the finger force's noise floor."""
CONTACT_FORCE = 0.5
"""Smallest rise [N] of the finger force that counts as contact."""
LIFT = 0.005
"""Rise [m] of the end effector after the onset that counts as lift-off."""
MOTION_SPEED = 0.005
"""End-effector speed [m/s] that counts as motion."""


@dataclass(frozen=True)
class Phases:
    """Times [s] from the recording's first tick; None where the data show no such phase."""

    contact_s: float | None
    w0_m: float | None
    liftoff_s: float | None
    motion_s: float | None
    in_contact_at_start: bool

    @property
    def start_s(self) -> float:
        """Where the replay starts, and the flexible estimator with it: the contact onset if
        the recording shows one, else 0."""
        return self.contact_s if self.contact_s is not None else 0.0

    @property
    def inertial_start_s(self) -> float:
        """Where the inertial estimator starts: the lift-off if there is a support phase, else
        where the replay starts."""
        return self.liftoff_s if self.liftoff_s is not None else self.start_s

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _first(mask: NDArray[np.bool_], start: int = 0) -> int | None:
    hit = np.flatnonzero(mask[start:])
    return int(hit[0]) + start if hit.size else None


def find_phases(y: NDArray[np.float64], dt: float) -> Phases:
    """The phases of the inputs ``y`` (N, N_SENSOR) on a tick grid of ``dt`` [s]."""
    F, w = y[:, S_F1], y[:, S_W]
    n_floor = max(2, int(round(FLOOR_S / dt)))
    head = F[:n_floor][np.isfinite(F[:n_floor])]
    contact = w0 = None
    in_contact = True
    if head.size >= 2:
        med = float(np.median(head))
        sigma = 1.4826 * float(np.median(np.abs(head - med)))
        in_contact = med > CONTACT_FORCE
        if not in_contact:
            rise = _first(np.nan_to_num(F, nan=med) > med + max(CONTACT_FORCE, 8.0 * sigma),
                          n_floor)
            if rise is not None:
                quiet = np.flatnonzero(np.abs(np.nan_to_num(F[:rise], nan=med) - med)
                                       <= max(2.0 * sigma, 1e-9))
                contact = int(quiet[-1]) if quiet.size else rise
                ok = np.flatnonzero(np.isfinite(w[:contact + 1]))
                w0 = float(w[ok[-1]]) if ok.size else None
    liftoff = None
    z = y[:, S_P + 2]
    if contact is not None and np.isfinite(z[contact]):
        liftoff = _first(np.nan_to_num(z - z[contact], nan=0.0) > LIFT, contact)
    speed = np.linalg.norm(np.nan_to_num(y[:, S_V:S_V + 3]), axis=1)
    rest = 0 if liftoff is None else _first(speed <= MOTION_SPEED, liftoff)  # the lift's end
    motion = None if rest is None else _first(speed > MOTION_SPEED, rest)

    def s(k: int | None) -> float | None:
        return None if k is None else k * dt

    return Phases(contact_s=s(contact), w0_m=w0, liftoff_s=s(liftoff), motion_s=s(motion),
                  in_contact_at_start=bool(in_contact))


__all__ = ["CONTACT_FORCE", "LIFT", "MOTION_SPEED", "Phases", "find_phases"]
