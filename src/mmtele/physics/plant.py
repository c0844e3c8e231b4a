"""The simulated robot backend's physics: a Cartesian end effector with a two-finger gripper
holding an object.

World frame ``W``, z up, gravity ``g_W``. The gripper's closing axis is the world y axis; the
gripper does not rotate. This is hardware, not control: it takes the robot side's actuation from
a :class:`~mmtele.seam.RobotCommand` (the Cartesian force ``f_ctrl_W`` of its impedance
controller and the width rate of its gripper servo, :mod:`mmtele.robot.controller`) and moves.
Bodies and state (the layout is :class:`X`):

- **End effector**, apparent Cartesian mass ``M_ee`` [kg], position ``p_ee_W`` and velocity
  ``v_ee_W`` shape (3,). Its own weight is compensated by the robot; the commanded force
  ``f_ctrl_W`` [N] drives it::

      M_ee a_ee = f_ctrl_W - f_o_W

- **Gripper**, width ``w`` [m] (finger-to-finger), moving at the commanded rate ``wdot`` [m/s].
- **Object**, mass ``m`` [kg], undeformed width ``w0`` [m], position ``p_o_W`` and velocity
  ``v_o_W``. Along the closing axis it shifts by ``s = p_o_y - p_ee_y`` between the fingers, so the
  penetrations are::

      x1 = (w0 - w)/2 + s,      x2 = (w0 - w)/2 - s

  Finger 1 sits on the +y side and pushes the object toward -y with ``F1``; finger 2 pushes toward
  +y with ``F2``; each is a contact of :mod:`mmtele.models.contact` (Hunt-Crossley or
  Kelvin-Voigt) that never pulls, optionally with up to two relaxing (Maxwell) branches per
  finger in parallel (:mod:`mmtele.models.relaxing`), whose forces are state (``Q1``, ``Q2``)
  advanced exactly over each step. Across the
  closing axis (x and z) the object is carried by friction, modelled as a stiff, damped spring
  from an anchor that slides when the tangential load exceeds ``mu (F1 + F2)`` (slip).
  With ``shift_free = 0`` (the rigid control experiment) the object is locked to the gripper along
  y and ``s = 0``.

The force that the hand applies to the object, which the wrist sensor reads, is
``f_o_W = (f_t_x, F2 - F1, f_t_z)``, so ``m a_o = f_o_W + m g_W``: the inertial sub-model
``F = m (a - g)`` holds for the object's own acceleration, and differs from the end effector's by
the shift dynamics. That is the coupling between the two sub-models.

Integrator: semi-implicit (symplectic) Euler at a fixed step ``h`` (1 ms)::

    v[k+1] = v[k] + h a(q[k], v[k]);   q[k+1] = q[k] + h v[k+1]

It is the integrator of MuJoCo's and most robotics simulators' default for stiff contact: it is
symplectic, so with damping off the energy oscillates within O(h) of its initial value without
drift (explicit Euler gains energy every cycle, and RK4 loses it slowly), and it is stable for
``omega h < 2`` where ``omega`` is the stiffest mode. At the default object (linearised grip
stiffness about 1.3e4 N/m on 0.305 kg) ``omega h ~ 0.2``; the scenario loader rejects a contact
stiff enough to break the bound. ``tests/test_sim.py`` checks the energy behaviour.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.models.contact import contact_force, contact_potential
from mmtele.models.relaxing import branch_potential, branch_step, relaxing_force
from mmtele.seam import RobotCommand, RobotMeasurement


class X(IntEnum):
    """Index of each entry of the plant state vector, shape (N_STATE,)."""

    P_EE = 0  # end-effector position [m], 3 entries
    V_EE = 3  # end-effector velocity [m/s], 3 entries
    P_O = 6  # object position [m], 3 entries
    V_O = 9  # object velocity [m/s], 3 entries
    W = 12  # gripper width [m]
    WDOT = 13  # gripper width rate [m/s]
    ANCHOR_X = 14  # friction anchor, object-minus-gripper offset along x [m]
    ANCHOR_Z = 15  # friction anchor, object-minus-gripper offset along z [m]
    Q1 = 16  # finger 1's relaxing branches' forces [N], MAX_BRANCHES entries
    Q2 = 18  # finger 2's [N], MAX_BRANCHES entries
    N_STATE = 20


class Truth(IntEnum):
    """Index of each entry of the plant's true output vector, shape (N_TRUTH,)."""

    F1 = 0  # finger-1 normal force [N]
    F2 = 1  # finger-2 normal force [N]
    X1 = 2  # finger-1 penetration [m]
    X2 = 3  # finger-2 penetration [m]
    X1DOT = 4  # finger-1 penetration rate [m/s]
    S = 5  # object shift along the closing axis [m]
    F_WRIST = 6  # force of the hand on the object, f_o_W [N], 3 entries
    A_EE = 9  # end-effector acceleration [m/s^2], 3 entries
    A_O = 12  # object acceleration [m/s^2], 3 entries
    SLIP = 15  # 1 while the object slips across the closing axis, else 0
    F_CTRL = 16  # tracking controller force [N], 3 entries
    F1_RELAX = 19  # finger 1's relaxing branches' summed force [N] (0 without branches)
    N_TRUTH = 20


N_TRUTH = int(Truth.N_TRUTH)


class PlantParams(NamedTuple):
    """Physical parameters of the end effector, gripper and object (SI units)."""

    ee_mass: float  # M_ee, apparent Cartesian mass of the end effector [kg]
    obj_mass: float  # m [kg]
    w0: float  # undeformed object width along the closing axis [m]
    contact: int  # a model of mmtele.models.contact
    K: float  # stiffness [N/m^n] (Kelvin-Voigt: [N/m])
    B: float  # damping [N s/m^(n+1)] (Kelvin-Voigt: [N s/m])
    n: float  # Hunt-Crossley exponent [-] (unused by Kelvin-Voigt)
    shift_free: float  # 1.0: the object may shift along the closing axis; 0.0: locked
    mu: float  # friction coefficient across the closing axis [-]
    k_t: float  # tangential carry stiffness [N/m]
    c_t: float  # tangential carry damping [N s/m]
    g_x: float  # gravity [m/s^2]
    g_y: float
    g_z: float
    k_r1: float = 0.0  # relaxing branch 1's stiffness [N/m] (0: no branch)
    tau_r1: float = 1.0  # its time constant [s]
    k_r2: float = 0.0  # branch 2's [N/m]
    tau_r2: float = 1.0  # [s]


@njit(cache=True)
def _relaxes(p: PlantParams) -> bool:
    """Whether the object has relaxing branches."""
    return p.k_r1 > 0.0 or p.k_r2 > 0.0


@njit(cache=True)
def _contact(p: PlantParams, x: float, xdot: float, q_sum: float) -> float:
    if _relaxes(p):
        return relaxing_force(p.contact, x, xdot, p.K, p.B, p.n, q_sum)
    return contact_force(p.contact, x, xdot, p.K, p.B, p.n)


@njit(cache=True, inline="always")
def _branches_step(x: NDArray[np.float64], p: PlantParams, at: int, pen: float,
                   pen_dot: float, h: float) -> None:
    """One finger's relaxing branches (state entries ``at``, ``at + 1``) over the step ``h``."""
    x[at] = branch_step(x[at], pen, pen_dot, p.k_r1, p.tau_r1, h)
    x[at + 1] = branch_step(x[at + 1], pen, pen_dot, p.k_r2, p.tau_r2, h)


@njit(cache=True, inline="always")
def _move_gripper(x: NDArray[np.float64], cmd: NDArray[np.float64], p: PlantParams, w: float,
                  h: float) -> None:
    """The gripper from width ``w`` [m] at the commanded rate over the step ``h`` [s], then
    the relaxing branches (:func:`_relaxing_step`), which the new penetration rates drive."""
    x[X.WDOT] = cmd[RobotCommand.WDOT]
    x[X.W] = w + h * cmd[RobotCommand.WDOT]
    if _relaxes(p):
        _relaxing_step(x, p, h)


@njit(cache=True, inline="always")
def _relaxing_step(x: NDArray[np.float64], p: PlantParams, h: float) -> None:
    """Both fingers' relaxing branches over the step ``h`` [s], exactly, driven by the
    penetration rates the positions just moved with (the state ``x`` after the step): a
    branch's spring then stretches exactly as its finger presses (a stiff branch, tau -> inf,
    holds q = k x), as the semi-implicit step needs. Driven by the step's starting rates, the
    spring ran ahead of the positions and the oscillation of the object between the fingers
    gained energy every cycle."""
    _, x1, x2, x1dot, x2dot = _penetrations(x, p)
    _branches_step(x, p, X.Q1, x1, x1dot, h)
    _branches_step(x, p, X.Q2, x2, x2dot, h)


@njit(cache=True, inline="always")
def _penetrations(x: NDArray[np.float64],
                  p: PlantParams) -> tuple[float, float, float, float, float]:
    """The shift ``s`` along the closing axis at state ``x``, both penetrations and their
    rates."""
    if p.shift_free > 0.5:
        s = x[X.P_O + 1] - x[X.P_EE + 1]
        sdot = x[X.V_O + 1] - x[X.V_EE + 1]
    else:
        s = 0.0
        sdot = 0.0
    half = 0.5 * (p.w0 - x[X.W])
    x1 = half + s  # x1 = (w0 - w)/2 + s
    x2 = half - s  # x2 = (w0 - w)/2 - s
    return s, x1, x2, -0.5 * x[X.WDOT] + sdot, -0.5 * x[X.WDOT] - sdot


@njit(cache=True)
def _fingers(x: NDArray[np.float64],
             p: PlantParams) -> tuple[float, float, float, float, float, float]:
    """The contact along the closing axis at state ``x``: the shift ``s``, both penetrations,
    finger 1's penetration rate, and both finger forces."""
    s, x1, x2, x1dot, x2dot = _penetrations(x, p)
    F1 = _contact(p, x1, x1dot, x[X.Q1] + x[X.Q1 + 1])
    F2 = _contact(p, x2, x2dot, x[X.Q2] + x[X.Q2 + 1])
    return s, x1, x2, x1dot, F1, F2


@njit(cache=True)
def plant_measure(x: NDArray[np.float64], p: PlantParams, t: float,
                  meas: NDArray[np.float64]) -> None:
    """The robot's own state at time ``t`` [s] into ``meas`` (a RobotMeasurement row, entries
    ``STAMP`` to ``F_GRIP``): end-effector position and velocity, gripper width and rate, and the
    gripper's grasp force, the mean of the two finger forces (what a gripper reads from its motor
    current)."""
    meas[RobotMeasurement.STAMP] = t
    for i in range(3):
        meas[RobotMeasurement.P_EE + i] = x[X.P_EE + i]
        meas[RobotMeasurement.V_EE + i] = x[X.V_EE + i]
    meas[RobotMeasurement.W] = x[X.W]
    meas[RobotMeasurement.WDOT] = x[X.WDOT]
    _, _, _, _, F1, F2 = _fingers(x, p)
    meas[RobotMeasurement.F_GRIP] = 0.5 * (F1 + F2)


def plant_init(
    p: PlantParams, p_ee_W: NDArray[np.float64], w: float, kp: float
) -> NDArray[np.float64]:
    """State at rest: the end effector at ``p_ee_W``, the gripper at width ``w``, the object
    centred and hanging in static equilibrium on the friction carry, with the end effector sagged
    under its weight on a controller of stiffness ``kp`` [N/m]."""
    x = np.zeros(X.N_STATE)
    x[X.P_EE : X.P_EE + 3] = p_ee_W
    x[X.P_O : X.P_O + 3] = p_ee_W
    x[X.W] = w
    # static sag of the friction spring under the object's weight: k_t d = m g
    x[X.P_O] += p.obj_mass * p.g_x / p.k_t
    x[X.P_O + 2] += p.obj_mass * p.g_z / p.k_t
    # the end effector sags under the object's weight too: kp dp = m g
    sag = p.obj_mass * np.array([p.g_x, p.g_y, p.g_z]) / kp
    x[X.P_EE : X.P_EE + 3] += sag
    x[X.P_O : X.P_O + 3] += sag
    return x


@njit(cache=True, inline="always")
def _friction(x: NDArray[np.float64], p: PlantParams, F1: float,
              F2: float) -> tuple[float, float, float]:
    """The friction carry across the closing axis (x and z) [N], a spring and damper to an
    anchor that slides once the carry would pass mu (F1 + F2); and whether it slipped (0 or 1)."""
    dx = x[X.P_O] - x[X.P_EE] - x[X.ANCHOR_X]
    dz = x[X.P_O + 2] - x[X.P_EE + 2] - x[X.ANCHOR_Z]
    dxdot = x[X.V_O] - x[X.V_EE]
    dzdot = x[X.V_O + 2] - x[X.V_EE + 2]
    ftx = -p.k_t * dx - p.c_t * dxdot
    ftz = -p.k_t * dz - p.c_t * dzdot
    f_lim = p.mu * (F1 + F2)
    ft = math.sqrt(ftx * ftx + ftz * ftz)
    slip = 0.0
    if ft > f_lim:
        slip = 1.0
        scale = f_lim / ft if ft > 0.0 else 0.0
        ftx *= scale
        ftz *= scale
        # the anchor slides so that the spring carries exactly the friction limit
        x[X.ANCHOR_X] = x[X.P_O] - x[X.P_EE] + (ftx + p.c_t * dxdot) / p.k_t
        x[X.ANCHOR_Z] = x[X.P_O + 2] - x[X.P_EE + 2] + (ftz + p.c_t * dzdot) / p.k_t
    return ftx, ftz, slip


@njit(cache=True)
def plant_step(
    x: NDArray[np.float64],
    cmd: NDArray[np.float64],
    p: PlantParams,
    h: float,
    truth: NDArray[np.float64],
) -> None:
    """Advance the state ``x`` (shape (N_STATE,)) by one step ``h`` [s] in place.

    Input: the command row ``cmd`` (RobotCommand layout), of which the plant takes the Cartesian
    force ``F_CTRL`` [N] (3,) and the gripper rate ``WDOT`` [m/s]. Output: the true signals at the
    start of the step into ``truth`` (shape (N_TRUTH,), layout :class:`Truth`).
    """
    w = x[X.W]
    # --- contact along the closing axis
    s, x1, x2, x1dot, F1, F2 = _fingers(x, p)

    # --- friction carry across the closing axis (x and z), slip above mu (F1 + F2)
    ftx, ftz, slip = _friction(x, p, F1, F2)

    # --- forces and accelerations
    g0 = p.g_x
    g1 = p.g_y
    g2 = p.g_z
    m = p.obj_mass
    M = p.ee_mass
    fc0 = cmd[RobotCommand.F_CTRL]
    fc1 = cmd[RobotCommand.F_CTRL + 1]
    fc2 = cmd[RobotCommand.F_CTRL + 2]
    fo0 = ftx
    fo2 = ftz
    ae0 = (fc0 - fo0) / M  # M_ee a_ee = f_ctrl - f_o
    ae2 = (fc2 - fo2) / M
    ao0 = fo0 / m + g0  # m a_o = f_o + m g
    ao2 = fo2 / m + g2
    if p.shift_free > 0.5:
        fo1 = F2 - F1
        ae1 = (fc1 - fo1) / M
        ao1 = fo1 / m + g1
    else:
        ae1 = (fc1 + m * g1) / (M + m)  # locked: end effector and object move as one
        ao1 = ae1
        fo1 = m * (ae1 - g1)

    truth[Truth.F1] = F1
    truth[Truth.F2] = F2
    truth[Truth.X1] = x1
    truth[Truth.X2] = x2
    truth[Truth.X1DOT] = x1dot
    truth[Truth.S] = s
    truth[Truth.F_WRIST] = fo0
    truth[Truth.F_WRIST + 1] = fo1
    truth[Truth.F_WRIST + 2] = fo2
    truth[Truth.A_EE] = ae0
    truth[Truth.A_EE + 1] = ae1
    truth[Truth.A_EE + 2] = ae2
    truth[Truth.A_O] = ao0
    truth[Truth.A_O + 1] = ao1
    truth[Truth.A_O + 2] = ao2
    truth[Truth.SLIP] = slip
    truth[Truth.F_CTRL] = fc0
    truth[Truth.F_CTRL + 1] = fc1
    truth[Truth.F_CTRL + 2] = fc2
    truth[Truth.F1_RELAX] = x[X.Q1] + x[X.Q1 + 1]

    # --- semi-implicit Euler: velocities first, then positions with the new velocities
    x[X.V_EE] += h * ae0
    x[X.V_EE + 1] += h * ae1
    x[X.V_EE + 2] += h * ae2
    x[X.V_O] += h * ao0
    x[X.V_O + 1] += h * ao1
    x[X.V_O + 2] += h * ao2
    for i in range(3):
        x[X.P_EE + i] += h * x[X.V_EE + i]
        x[X.P_O + i] += h * x[X.V_O + i]

    _move_gripper(x, cmd, p, w, h)


@njit(cache=True)
def plant_energy(x: NDArray[np.float64], p_cmd_W: NDArray[np.float64], kp: float,
                 p: PlantParams) -> float:
    """Mechanical energy [J] of the plant under an impedance controller of stiffness ``kp``
    [N/m] holding the fixed target ``p_cmd_W``: kinetic energy of both bodies, the controller's
    spring, both contacts (their relaxing branches' springs too), the friction spring, and the
    object's gravity potential.

    The end effector's own weight is compensated, so it has no gravity term. With every damping
    term off and the gripper held, :func:`plant_step` under that controller keeps this within
    O(h) of its start.
    """
    e = 0.0
    for i in range(3):
        e += 0.5 * p.ee_mass * x[X.V_EE + i] ** 2
        e += 0.5 * p.obj_mass * x[X.V_O + i] ** 2
        e += 0.5 * kp * (p_cmd_W[i] - x[X.P_EE + i]) ** 2
    g = (p.g_x, p.g_y, p.g_z)
    for i in range(3):
        e -= p.obj_mass * g[i] * x[X.P_O + i]
    s = x[X.P_O + 1] - x[X.P_EE + 1] if p.shift_free > 0.5 else 0.0
    half = 0.5 * (p.w0 - x[X.W])
    e += (contact_potential(p.contact, half + s, p.K, p.n)
          + contact_potential(p.contact, half - s, p.K, p.n))
    e += branch_potential(x[X.Q1], p.k_r1) + branch_potential(x[X.Q1 + 1], p.k_r2)  # q^2/2k
    e += branch_potential(x[X.Q2], p.k_r1) + branch_potential(x[X.Q2 + 1], p.k_r2)
    dx = x[X.P_O] - x[X.P_EE] - x[X.ANCHOR_X]
    dz = x[X.P_O + 2] - x[X.P_EE + 2] - x[X.ANCHOR_Z]
    e += 0.5 * p.k_t * (dx * dx + dz * dz)
    return e
