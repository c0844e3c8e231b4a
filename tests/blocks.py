"""Python wrappers of the compiled blocks, one sample per call, for the tests: each one holds
a block's state and calls its compiled step, so a test can drive a filter or an estimator by
hand. The package runs the steps themselves inside its compiled loops."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.estimation.flexible import (
    THESIS_B0,
    THESIS_K0,
    THESIS_N0,
    flexible_theta_to_physical,
    thesis_flexible_predict,
    thesis_flexible_step,
    thesis_flexible_theta0,
)
from mmtele.estimation.inertial import THESIS_M0, thesis_inertial_step
from mmtele.estimation.info_rls import MAX_P, IRConfig, ir_add, ir_begin, ir_end, ir_state
from mmtele.models.inertial import GRAVITY_W
from mmtele.physics.sensors import Sensors, sensor_bank_step
from mmtele.signals.differentiate import diff_bank_step
from mmtele.signals.filters import design_lowpass, sos_bank_init, sos_bank_step


class ThesisFlexibleEstimator:
    """Object form of :func:`thesis_flexible_step`.

    Ports: inputs penetration ``x`` [m], rate ``xdot`` [m/s], finger force ``F`` [N]; outputs
    ``K`` [N/m^n], ``B`` [N s/m^(n+1)], ``n`` [-] and the counts of used and skipped samples.
    """

    def __init__(
        self,
        K0: float = THESIS_K0,
        B0: float = THESIS_B0,
        n0: float = THESIS_N0,
        P0: float = 100.0,
        lam: float = 0.9998,
    ) -> None:
        self.theta = thesis_flexible_theta0(K0, B0, n0)
        self.P = P0 * np.eye(3)
        self.lam = lam
        self.counts = np.zeros(2, dtype=np.int64)
        self._phi = np.zeros(3)

    def update(self, x: float, xdot: float, F: float) -> bool:
        """Fold in one sample; returns whether it was used (False: skipped and counted)."""
        return bool(
            thesis_flexible_step(
                self.theta, self.P, self._phi, self.counts, x, xdot, F, self.lam
            )
        )

    def predict(self, x: float, xdot: float) -> float:
        """Force [N] the current estimate predicts at ``(x, xdot)``."""
        return float(thesis_flexible_predict(self.theta, x, xdot))

    @property
    def physical(self) -> tuple[float, float, float]:
        """Current ``(K, B, n)``."""
        K, B, n = flexible_theta_to_physical(self.theta)
        return float(K), float(B), float(n)

    @property
    def used(self) -> int:
        return int(self.counts[0])

    @property
    def skipped(self) -> int:
        return int(self.counts[1])


class ThesisInertialEstimator:
    """Object form of :func:`thesis_inertial_step`.

    Ports: inputs acceleration ``a_W`` [m/s^2] and wrist force ``F_W`` [N], shape (3,); output
    the per-axis mass estimate ``m_hat`` [kg], shape (3,).
    """

    def __init__(
        self,
        m0: float = THESIS_M0,
        P0: float = 1.0,
        lam: float = 0.9998,
        g_W: NDArray[np.float64] | None = None,
    ) -> None:
        self.m_hat = np.full(3, float(m0))
        self.P = np.full(3, float(P0))
        self.lam = lam
        self.g_W = GRAVITY_W.copy() if g_W is None else np.asarray(g_W, float)
        self.counts = np.zeros((3, 2), dtype=np.int64)

    def update(self, a_W: NDArray[np.float64], F_W: NDArray[np.float64]) -> None:
        """Fold in one sample of acceleration and force."""
        thesis_inertial_step(
            self.m_hat,
            self.P,
            self.counts,
            np.asarray(a_W, dtype=np.float64),
            np.asarray(F_W, dtype=np.float64),
            self.g_W,
            self.lam,
        )

    def predict(self, a_W: NDArray[np.float64]) -> NDArray[np.float64]:
        """Force [N], shape (3,), the current per-axis masses predict."""
        return np.asarray(self.m_hat * (np.asarray(a_W, dtype=float) - self.g_W))


class InformationRLS:
    """Object form of the core for one linear regression ``y = phi^T theta``.

    Ports: inputs ``phi`` shape (p,) and ``y``; outputs ``theta`` shape (p,), the flags of
    identifiable parameters and their marginal variances. ``reset_threshold``: change detection
    (inf: off), with its arming rule.
    """

    def __init__(
        self,
        theta0: NDArray[np.float64] | list[float],
        scale: NDArray[np.float64] | list[float] | None = None,
        P0: float = 1e4,
        lam: float = 1.0,
        sigma: float = 1.0,
        tol: float = 0.05,
        dead_zone: float = 0.0,
        lo: NDArray[np.float64] | list[float] | None = None,
        hi: NDArray[np.float64] | list[float] | None = None,
        reset_threshold: float = math.inf,
    ) -> None:
        theta0 = np.asarray(theta0, dtype=float)
        p = theta0.size
        if not 1 <= p <= MAX_P:
            raise ValueError(f"1 to {MAX_P} parameters, got {p}")
        if not 0.0 < lam <= 1.0:
            raise ValueError(f"forgetting factor lam must lie in (0, 1], got {lam}")
        self.st = ir_state(theta0, np.ones(p) if scale is None else scale, P0, sigma,
                           np.full(p, -np.inf) if lo is None else lo,
                           np.full(p, np.inf) if hi is None else hi)
        self.cfg = IRConfig(lam=lam, sigma2=sigma * sigma, tol=tol, dead_zone=dead_zone,
                            tol_step=tol, reset_threshold=reset_threshold)

    @property
    def theta(self) -> NDArray[np.float64]:
        return np.asarray(self.st.theta_s * self.st.s)

    @property
    def variance(self) -> NDArray[np.float64]:
        """Marginal variances of ``theta`` in its own units."""
        return np.asarray(self.st.var_s * self.st.s**2)

    @property
    def flags(self) -> NDArray[np.int64]:
        return self.st.flags

    @property
    def R(self) -> NDArray[np.float64]:
        return self.st.R

    @property
    def resets(self) -> int:
        """Times the change detector has reset the information."""
        return int(self.st.counts[3])

    def update(self, phi: NDArray[np.float64], y: float) -> float:
        """Fold in one sample; returns the a-priori error. NaN input changes nothing."""
        phi = np.asarray(phi, dtype=float)
        if not (np.all(np.isfinite(phi)) and math.isfinite(y)):
            self.st.counts[1] += 1
            return float("nan")
        e = float(y - phi @ self.theta)
        ir_begin(self.st, self.cfg)
        self.st.phi_s[:] = phi * self.st.s
        ir_add(self.st, self.cfg, e)
        ir_end(self.st, self.cfg)
        return e


class LowPass:
    """A low-pass filter bank for per-sample use from Python.

    Ports: input ``x`` shape (n_channels,) in any unit; output the filtered ``y`` in the same unit.
    """

    def __init__(
        self, cutoff_hz: float, rate_hz: float, order: int = 2, n_channels: int = 1
    ) -> None:
        self.sos = design_lowpass(cutoff_hz, rate_hz, order)
        self.z = np.zeros((n_channels, self.sos.shape[0], 2))
        self._y = np.zeros(n_channels)
        self._started = False

    def reset(self, x0: NDArray[np.float64] | float) -> None:
        """Put the filter at rest on the input ``x0``."""
        self.z = sos_bank_init(self.sos, np.broadcast_to(x0, self._y.shape).copy())
        self._started = True

    def step(self, x: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Filter one sample; returns a new array of shape (n_channels,)."""
        xv = np.broadcast_to(np.asarray(x, dtype=np.float64), self._y.shape).copy()
        sos_bank_step(self.sos, self.z, xv, self._y)
        return self._y.copy()


class Differentiator:
    """Backward-difference differentiator for per-sample use from Python.

    Ports: input ``x`` shape (n_channels,) [u]; output ``dx/dt`` shape (n_channels,) [u/s].
    The first sample yields zero (the state starts on it).
    """

    def __init__(self, h: float, n_channels: int = 1) -> None:
        if h <= 0.0:
            raise ValueError(f"step h must be > 0 s, got {h}")
        self.h = h
        self.x_prev = np.zeros(n_channels)
        self._y = np.zeros(n_channels)
        self._started = False

    def step(self, x: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Differentiate one sample; returns a new array of shape (n_channels,)."""
        xv = np.broadcast_to(np.asarray(x, dtype=np.float64), self._y.shape).copy()
        if not self._started:
            self.x_prev[:] = xv
            self._started = True
        diff_bank_step(self.x_prev, xv, self.h, self._y)
        return self._y.copy()


@dataclass
class SensorBank:
    """Arrays describing a bank of sensor channels, and their run-time state.

    Ports: input the true signals, shape (n_ch,); output the measured signals, shape (n_ch,), in
    the same units.
    """

    names: tuple[str, ...]
    decim: NDArray[np.int64]
    latency: NDArray[np.int64]
    sigma: NDArray[np.float64]
    bias: NDArray[np.float64]
    resolution: NDArray[np.float64]
    lo: NDArray[np.float64]
    hi: NDArray[np.float64]

    def __post_init__(self) -> None:
        n = len(self.names)
        self.state = Sensors(
            hist=np.zeros((int(self.latency.max()) + 1, n)), decim=self.decim,
            latency=self.latency, sigma=self.sigma, bias=self.bias, resolution=self.resolution,
            lo=self.lo, hi=self.hi, noise=np.zeros((1, n)), held=np.zeros(n),
            saturated=np.zeros(n, dtype=np.int64))

    @property
    def saturated(self) -> NDArray[np.int64]:
        return self.state.saturated

    @property
    def n_channels(self) -> int:
        return len(self.names)

    def step(
        self, k: int, u: NDArray[np.float64], noise: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Measure the true signals ``u`` at tick ``k`` with this tick's unit draws ``noise``."""
        y = np.empty(self.n_channels)
        sensor_bank_step(k, np.asarray(u, float), self.state, np.asarray(noise, float), y)
        return y


def width_from_onset(w_at_onset: float, F_threshold: float, K: float, n: float) -> float:
    """Undeformed width [m] from the grip width at contact onset.

    At the first tick where the finger force crosses ``F_threshold`` the penetration is
    ``x_th = (F_th / K)^(1/n)``, so ``w0 = w + 2 x_th`` (each finger penetrates ``x_th``).
    """
    if not (K > 0.0 and n > 0.0 and F_threshold >= 0.0):
        raise ValueError("need K > 0, n > 0 and F_threshold >= 0")
    return w_at_onset + 2.0 * (F_threshold / K) ** (1.0 / n)


@njit(cache=True)
def onset_step(state: np.ndarray, w: float, F: float, F_threshold: float) -> bool:
    """Watch for contact onset: ``state = [onset_seen, w_at_onset]``. Returns True on the tick
    the finger force first rises through ``F_threshold`` while the gripper closes."""
    if state[0] > 0.5 or not (math.isfinite(w) and math.isfinite(F)):
        return False
    if F >= F_threshold:
        state[0] = 1.0
        state[1] = w
        return True
    return False
