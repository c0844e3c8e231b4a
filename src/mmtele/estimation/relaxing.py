"""The relaxing contact's estimator: Hunt-Crossley with one Maxwell branch in parallel
(:mod:`mmtele.models.relaxing`), as a bank of Gauss-Newton estimators, one per time constant on
a grid, weighed by how well each predicts.

Each member ``m`` of the bank fits, with its time constant ``tau_m`` fixed and
``theta = [ln K, B/K, n, k_r]``::

    F_hat = K x^n (1 + (B/K) xdot) + k_r h_m
    h_m  <- a_m h_m + tau_m (1 - a_m) xdot,   a_m = exp(-dt / tau_m)   (in contact; a_m h_m out)

``h_m`` is the branch's memory of the penetration rate [m], so that its force is ``q = k_r h_m``
(``dq/dt = k_r xdot - q / tau``, exact over the tick with the rate held). With the time constant
fixed, the model is the Hunt-Crossley fit of :mod:`mmtele.estimation.flexible_robust` plus one
linear regressor: each member is a recursive Gauss-Newton estimator on the information-form core,
with its flags, its noise from the data and its change detector.

**Why a bank.** The time constant reaches the force only through the whole history of ``h``, and
the fit is not convex in it. Measured on a hold-and-release of the paper block with a 3000 N/m,
2 s branch, from the thesis's guess:

- Gauss-Newton on all five parameters (the time constant by its propagated sensitivity) ran
  ``tau`` to 0.054 s and ``n`` to its bound at the first squeeze (``K`` 1672, ``n`` 0.51) and did
  not recover, with or without a tight prior on ``ln tau``;
- variable projection of ``tau`` over a grid, on the residual of the drifting joint estimate,
  preferred whatever time constant the estimate held (1.05 s from 1 s);
- with the time constant fixed at the truth, Gauss-Newton on the other four found each within
  0.1 % by the first squeeze's end, and at half the truth it stayed stable.

So the bank runs members at fixed time constants (:data:`TAU_BANK`, a factor of two apart
over 0.2-12.8 s) and weighs them by their a-priori squared errors over the estimator's window,
``S_m = sum lam^(k-i) e_m,i^2`` (the multiple-model approach, Magill 1965): the best member
predicts, and the estimate is refined between members by the parabola through the best ``S`` and
its neighbours' in ``ln tau``::

    u* = ln tau_b + d (S_(b-1) - S_(b+1)) / (2 (S_(b-1) - 2 S_b + S_(b+1)))

``tau_r = exp(u*)``, and ``K``, ``B``, ``n`` and ``k_r`` are the members' interpolated linearly in
``ln tau`` between the two around ``u*``. The curvature ``c = d^2 S / d(ln tau)^2`` is the profile
likelihood's, with the other parameters re-fitted at each ``tau``: ``var(ln tau_r) = 2 sigma^2 /
c``, ``sigma^2`` the best member's residual variance.

**Identifiability.** Each member's ``k_r`` starts at 0 (no relaxation) and is bounded below by 0.
``tau_r`` is flagged identifiable only when the best member's ``k_r`` is, the best member is inside
the bank (at an end, the grid decided it), the relative deviation is below the core's ``tol`` and
the window has watched the branch relax under a held penetration for a time constant
(:func:`relax_confidence`).
On a held grip ``h`` is zero, every member predicts alike and nothing about the branch is claimed.
A single sinusoidal squeeze tells the branch apart from the elastic branch's damping only through
the force's shape (a linear branch is a spring and a damper at any one frequency); a step held
for several time constants identifies it.

**Cost.** Each member updates on one tick in :data:`BANK_EVERY`, the members staggered so that
at most two update on any tick, with the forgetting per update raised to that power (the same
memory in seconds); every member's memory ``h_m`` advances every tick. The finger force and the
penetration are low-passed at 10 Hz, so samples 10 ms apart carry nearly all the information
of the ten between them; updating all thirteen members every tick made the simulation 3.5 times
slower (5 against 17 times real time on ``relax-hold``). ``benchmarks/live_tick.py`` times the
robot side's tick with the bank.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.estimation.info_rls import (
    MODE_GRADIENT,
    IRConfig,
    IRState,
    ir_add,
    ir_begin,
    ir_end,
    ir_flag_mask,
    ir_sigma2,
    ir_state,
    ir_std,
)
from mmtele.models.relaxing import DLN_TAU, TAU_GRID

P_LNK, P_BETA, P_N, P_KR, N_PARAMS = range(5)
"""The parameters' order in each member's estimate: ``ln K``, ``B/K``, ``n``, ``k_r``."""
TAU_BANK: NDArray[np.float64] = TAU_GRID
"""The members' time constants [s]: the grid of :data:`mmtele.models.relaxing.TAU_GRID`, 0.2 to
12.8 s, a factor of the square root of two apart, on which the operator side keeps its branch's
strains too."""
N_BANK = TAU_BANK.shape[0]
BANK_EVERY = 10
"""Each member updates on one tick in this many (:func:`relax_step`)."""
SCALES = (1.0, 1.0, 1.0, 1.0e3)
"""Each parameter's natural size: ``ln K``, ``B/K`` [s/m], ``n``, ``k_r`` [N/m]."""
INTERP = 0.1
"""The interpolation's own error in ``ln tau``, as a share of the bank's step, added to the
profile's statistical deviation: on hold-and-release records with branches of 0.5, 2 and 6 s the
vertex fell 0.01-0.07 steps from the truth, which a deviation from the curvature alone (0.001
steps) did not cover."""
# the memory (Estimators.relax_br): per member h_m [m] and S_m [N^2]; then the estimate:
# ln tau, its curvature, the best member, ln K, B/K, n, k_r interpolated, and their slopes in
# ln tau between the two members around it
_H, _S = 0, N_BANK
M_LNTAU, M_CURV, M_BEST = 2 * N_BANK, 2 * N_BANK + 1, 2 * N_BANK + 2
M_THETA = 2 * N_BANK + 3  # N_PARAMS entries
M_SLOPE = M_THETA + N_PARAMS  # N_PARAMS entries
M_TICK = M_SLOPE + N_PARAMS  # ticks seen, for the members' turns
M_HELD = M_TICK + 1  # time [s] the window watched the branch relax under a held penetration
M_SIZE = M_HELD + 1
HELD_RATE = 5e-5
"""A penetration rate [m/s] below this is held (the filtered rate of a held grip on the native
plant stays within 8 um/s on 99 % of ticks; a 0.25 Hz squeeze of 3 mm is below it 1 % of the
time)."""
VISIBLE = 10.0
"""The branch's force counts as watched relaxing while it is this many times the residual's
deviation."""

class RelaxBank(NamedTuple):
    """The bank's members, stacked: each field is :class:`~mmtele.estimation.info_rls.IRState`'s
    with a leading axis of one row per member (:data:`TAU_BANK`); :func:`member` is member ``m``
    as an ``IRState`` of views. One structure of arrays, not a tuple of thirteen states: a tuple
    indexed at run time is compiled as a switch over its members, which made the first compile
    of the simulation's loops take twice as long."""

    theta_s: NDArray[np.float64]  # (M, p)
    R: NDArray[np.float64]  # (M, p, p)
    R0: NDArray[np.float64]  # (M, p, p)
    b: NDArray[np.float64]  # (M, p)
    s: NDArray[np.float64]  # (M, p)
    lo_s: NDArray[np.float64]  # (M, p)
    hi_s: NDArray[np.float64]  # (M, p)
    flags: NDArray[np.int64]  # (M, p)
    var_s: NDArray[np.float64]  # (M, p)
    phi_s: NDArray[np.float64]  # (M, p)
    counts: NDArray[np.int64]  # (M, 4)
    alarm: NDArray[np.float64]  # (M, N_ALARM)
    mode: NDArray[np.int64]  # (M, 1)


@njit(cache=True)
def member(bank: RelaxBank, m: int) -> IRState:
    """Member ``m`` of the bank, its rows as an information-form state (views, no copy)."""
    return IRState(theta_s=bank.theta_s[m], R=bank.R[m], R0=bank.R0[m], b=bank.b[m],
                   s=bank.s[m], lo_s=bank.lo_s[m], hi_s=bank.hi_s[m], flags=bank.flags[m],
                   var_s=bank.var_s[m], phi_s=bank.phi_s[m], counts=bank.counts[m],
                   alarm=bank.alarm[m], mode=bank.mode[m])


@njit(cache=True)
def relax_model(st: IRState, h: float, x: float, xdot: float) -> float:
    """A member's force [N] at penetration ``x`` [m] > 0 and rate ``xdot`` [m/s] with its
    branch's memory ``h`` [m], before the contact's clip; the Jacobian in scaled parameters into
    ``st.phi_s``."""
    th, s, phi = st.theta_s, st.s, st.phi_s
    lnK = th[P_LNK] * s[P_LNK]
    beta = th[P_BETA] * s[P_BETA]
    n = th[P_N] * s[P_N]
    k_r = th[P_KR] * s[P_KR]
    Kxn = math.exp(lnK + n * math.log(x))
    f_e = Kxn * (1.0 + beta * xdot)  # F_e = K x^n (1 + (B/K) xdot)
    phi[P_LNK] = f_e * s[P_LNK]  # dF/d ln K = F_e
    phi[P_BETA] = Kxn * xdot * s[P_BETA]  # dF/d(B/K) = K x^n xdot
    phi[P_N] = f_e * math.log(x) * s[P_N]  # dF/dn = F_e ln x
    phi[P_KR] = h * s[P_KR]  # dF/dk_r = h
    return f_e + k_r * h  # F = F_e + k_r h


@njit(cache=True)
def _in_contact(x: float, xdot: float) -> bool:
    return math.isfinite(x) and math.isfinite(xdot) and x > 0.0


@njit(cache=True)
def relax_predict(bank: RelaxBank, br: NDArray[np.float64], x: float,
                  xdot: float) -> float:
    """The force [N] the best member predicts at ``(x, xdot)``, clipped at zero (a finger never
    pulls); 0 out of contact."""
    if not _in_contact(x, xdot):
        return 0.0
    b = int(br[M_BEST])
    f = relax_model(member(bank, b), br[_H + b], x, xdot)
    return f if f > 0.0 else 0.0


@njit(cache=True)
def _member_step(st: IRState, cfg: IRConfig, br: NDArray[np.float64], m: int, tau: float,
                 lam: float, x: float, xdot: float, F: float, dt: float, turn: bool) -> bool:
    """Member ``m``: on its ``turn``, its a-priori error into ``S_m`` and one Gauss-Newton
    update; on every tick its memory."""
    used = False
    if turn and _in_contact(x, xdot) and math.isfinite(F):
        ir_begin(st, cfg)
        f = relax_model(st, br[_H + m], x, xdot)
        if f > 0.0:
            e = F - f
            br[_S + m] = lam * br[_S + m] + e * e  # S_m = sum lam^(k-i) e_i^2
            ir_add(st, cfg, e)
            used = True
        ir_end(st, cfg)
    if turn and not used:
        st.counts[1] += 1
    a = math.exp(-dt / tau)
    u = xdot if _in_contact(x, xdot) else 0.0
    br[_H + m] = a * br[_H + m] + tau * (1.0 - a) * u  # h <- a h + tau (1 - a) xdot
    return used


@njit(cache=True)
def relax_step(bank: RelaxBank, cfg: IRConfig, br: NDArray[np.float64],
               taus: NDArray[np.float64], x: float, xdot: float, F: float, dt: float) -> bool:
    """The sample ``(x, xdot, F)`` into the members whose turn it is (one tick in
    :data:`BANK_EVERY` each, staggered; ``cfg.lam`` is the forgetting per update), every
    member's memory over the tick ``dt`` [s], then the estimate between them; True if the sample
    is in the model's domain. A sample out of contact, not finite, or where a member's force is
    clipped (a release faster than the object recovers: the contact is not pushing) only
    advances the memories."""
    used = False
    k = int(br[M_TICK])
    br[M_TICK] += 1.0
    for m in range(bank.theta_s.shape[0]):
        turn = (k + m) % BANK_EVERY == 0
        used |= _member_step(member(bank, m), cfg, br, m, taus[m], cfg.lam, x, xdot, F, dt, turn)
    if used:
        relax_interpolate(bank, br, taus)
    # how long the window has watched the branch's force decay under a held penetration,
    # where the elastic branch's damping does no work: what tells tau apart from B
    q = br[M_THETA + P_KR] * relax_memory_at(br, taus, br[M_LNTAU])
    sd = math.sqrt(ir_sigma2(member(bank, int(br[M_BEST])), cfg))
    held = _in_contact(x, xdot) and abs(xdot) < HELD_RATE and abs(q) > VISIBLE * sd
    br[M_HELD] = cfg.lam ** (1.0 / BANK_EVERY) * br[M_HELD] + (dt if held else 0.0)
    return _in_contact(x, xdot) and math.isfinite(F)


@njit(cache=True)
def _theta(st: IRState, i: int) -> float:
    return st.theta_s[i] * st.s[i]


@njit(cache=True)
def relax_interpolate(bank: RelaxBank, br: NDArray[np.float64],
                      taus: NDArray[np.float64]) -> None:
    """The estimate between the members: the best by ``S``, ``ln tau`` at the parabola's
    vertex through it and its neighbours, the profile's curvature there, and ``K``, ``B``, ``n``,
    ``k_r`` interpolated linearly in ``ln tau`` between the two members around it."""
    n_bank = taus.shape[0]
    b = 0
    for m in range(1, n_bank):
        if br[_S + m] < br[_S + b]:
            b = m
    br[M_BEST] = b
    u = math.log(taus[b])
    curv = 0.0
    if 0 < b < n_bank - 1:
        s_lo, s_b, s_hi = br[_S + b - 1], br[_S + b], br[_S + b + 1]
        curv = (s_lo - 2.0 * s_b + s_hi) / (DLN_TAU * DLN_TAU)  # d^2 S / d(ln tau)^2
        if curv > 0.0:
            u += 0.5 * (s_lo - s_hi) / (curv * DLN_TAU)  # the parabola's vertex
    br[M_LNTAU] = u
    br[M_CURV] = curv
    f = (u - math.log(taus[0])) / DLN_TAU
    j = min(max(int(math.floor(f)), 0), n_bank - 2)
    w = min(max(f - j, 0.0), 1.0)
    lo, hi = member(bank, j), member(bank, j + 1)
    for i in range(N_PARAMS):
        a, c = _theta(lo, i), _theta(hi, i)
        br[M_THETA + i] = (1.0 - w) * a + w * c  # linear in ln tau between the two
        br[M_SLOPE + i] = (c - a) / DLN_TAU  # d theta / d ln tau there


@njit(cache=True)
def relax_memory_at(br: NDArray[np.float64], taus: NDArray[np.float64], u: float) -> float:
    """The branch's memory ``h`` [m] at ``ln tau = u``, interpolated linearly in ``ln tau``
    between the members' (each runs at its own time constant, whatever the estimate)."""
    f = (u - math.log(taus[0])) / DLN_TAU
    j = min(max(int(math.floor(f)), 0), taus.shape[0] - 2)
    w = min(max(f - j, 0.0), 1.0)
    return (1.0 - w) * br[_H + j] + w * br[_H + j + 1]


@njit(cache=True)
def relax_frozen_predict(br: NDArray[np.float64], taus: NDArray[np.float64], K: float, B: float,
                         n: float, k_r: float, tau_r: float, x: float, xdot: float) -> float:
    """The force [N] of the relaxing model with parameters held at ``(K, B, n, k_r, tau_r)``
    at ``(x, xdot)``, its branch's memory the members' interpolated at ``tau_r``: what a model
    frozen at a stretch's start predicts over it (:mod:`mmtele.estimation.selection`)."""
    if not _in_contact(x, xdot):
        return 0.0
    xn = x**n
    f = K * xn + B * xn * xdot + k_r * relax_memory_at(br, taus, math.log(tau_r))
    return f if f > 0.0 else 0.0


@njit(cache=True)
def relax_physical(br: NDArray[np.float64]) -> tuple[float, float, float, float, float]:
    """``(K, B, n, k_r, tau_r)`` of the estimate: [N/m^n], [N s/m^(n+1)], [-], [N/m], [s]."""
    K = math.exp(br[M_THETA + P_LNK])
    return (K, br[M_THETA + P_BETA] * K, br[M_THETA + P_N], br[M_THETA + P_KR],
            math.exp(br[M_LNTAU]))


@njit(cache=True, inline="always")
def _total_std(st: IRState, br: NDArray[np.float64], i: int, var_u: float) -> float:
    """Parameter ``i``'s deviation: the best member's, and what ``var(ln tau)`` moves it by."""
    slope = br[M_SLOPE + i]
    return math.sqrt(ir_std(st, i) ** 2 + (slope * slope * var_u if slope != 0.0 else 0.0))


@njit(cache=True)
def relax_confidence(bank: RelaxBank, cfg: IRConfig, br: NDArray[np.float64],
                     n_bank: int) -> tuple[float, float, float, float, float, int]:
    """Standard deviations of ``K``, ``B``, ``n``, ``k_r`` and ``tau_r``, and the
    identifiability bits (0 ``K``, 1 ``B``, 2 ``n``, 4 ``k_r``, 5 ``tau_r``).

    ``ln tau_r``'s variance is the profile's, ``2 sigma^2 / c``, plus the interpolation's own
    (:data:`INTERP` of a step); each other parameter's is the best member's (at its time
    constant held) plus what the time constant's uncertainty moves it by,
    ``(d theta / d ln tau)^2 var(ln tau)``; until a hold has pinned ``tau_r``, ``ln tau_r`` is
    taken as known to half a step at best. A bit is set where the best member's core flags the
    parameter and its relative deviation is within ``cfg.tol``; ``tau_r``'s also needs ``k_r``
    identifiable, the best member inside the bank (at an end, the grid decided it), and the
    window to have watched the branch relax under a held penetration for at least ``tau_r``
    (:data:`HELD_RATE`, :data:`VISIBLE`). Without a hold, a squeeze at one frequency trades the
    branch off against the elastic branch's damping, which the profile does not show: on
    ``paper-relax`` (0.25 Hz) the neighbours' squared errors were 5 and 7 times the best's, a
    deviation of 3.5 %, while ``tau_r`` was 17 % off and ``B`` 15 times the truth."""
    b = int(br[M_BEST])
    st = member(bank, b)
    c = br[M_CURV]
    inside = 0 < b < n_bank - 1
    var_u = 2.0 * ir_sigma2(st, cfg) / c + (INTERP * DLN_TAU) ** 2 if c > 0.0 and inside \
        else math.inf
    K, B, n, k_r, tau = relax_physical(br)
    held = br[M_HELD] >= tau
    if not held:  # tau is not pinned by a hold: it is known to half a step at best
        var_u = max(var_u, (0.5 * DLN_TAU) ** 2)
    std_K = K * _total_std(st, br, P_LNK, var_u)  # from ln K
    std_B = K * _total_std(st, br, P_BETA, var_u)  # from B/K
    std_n = _total_std(st, br, P_N, var_u)
    std_k = _total_std(st, br, P_KR, var_u)
    mask = ir_flag_mask(st)
    flags = 0
    for bit, i, v, sdv in ((0, P_LNK, K, std_K), (1, P_BETA, B, std_B), (2, P_N, n, std_n),
                           (4, P_KR, k_r, std_k)):
        if mask >> i & 1 and sdv <= cfg.tol * abs(v):
            flags |= 1 << bit
    std_tau = tau * math.sqrt(var_u)
    if flags & 16 and std_tau <= cfg.tol * tau and held:
        flags |= 32
    return std_K, std_B, std_n, std_k, std_tau, flags


def relax_bank(K0: float, B0: float, n0: float, sigma: float, P0: float = 100.0,
               n_range: tuple[float, float] = (0.5, 2.5)) -> RelaxBank:
    """A fresh bank, one Gauss-Newton member per time constant of :data:`TAU_BANK`, each at
    ``(K0, B0, n0)`` with no relaxation (``k_r = 0``), for finger-force noise ``sigma`` [N].
    Bounds: ``K > 0``, ``B >= 0``, ``n`` in ``n_range``, ``k_r >= 0``."""
    if not (K0 > 0.0 and B0 >= 0.0):
        raise ValueError(f"initial guess needs K0 > 0 and B0 >= 0, got K0={K0}, B0={B0}")
    theta0 = [math.log(K0), B0 / K0, n0, 0.0]
    lo = [-np.inf, 0.0, n_range[0], 0.0]
    hi = [np.inf, np.inf, n_range[1], np.inf]
    one = ir_state(theta0, list(SCALES), P0, sigma, lo, hi, MODE_GRADIENT)
    rows: list[Any] = [np.ascontiguousarray(np.stack([f] * N_BANK)) for f in one]
    return RelaxBank(*rows)


def relax_memory(K0: float, B0: float, n0: float) -> NDArray[np.float64]:
    """A fresh memory: no history, the estimate at the initial guess with no relaxation and the
    time constant at the bank's middle."""
    br = np.zeros(M_SIZE)
    b = N_BANK // 2
    br[M_BEST] = b
    br[M_LNTAU] = math.log(TAU_BANK[b])
    br[M_THETA + P_LNK], br[M_THETA + P_BETA], br[M_THETA + P_N] = math.log(K0), B0 / K0, n0
    return br


@njit(cache=True)
def relax_fit(bank: RelaxBank, cfg: IRConfig, br: NDArray[np.float64],
              taus: NDArray[np.float64], x: NDArray[np.float64], xdot: NDArray[np.float64],
              F: NDArray[np.float64], dt: float) -> int:
    """:func:`relax_step` over a whole record of penetrations ``x`` [m], rates ``xdot`` [m/s]
    and finger forces ``F`` [N] (each (N,)), one sample per tick ``dt`` [s]: an offline fit, as
    the robot side would have made it; returns the samples in the model's domain."""
    used = 0
    for i in range(x.shape[0]):
        if relax_step(bank, cfg, br, taus, x[i], xdot[i], F[i], dt):
            used += 1
    return used
