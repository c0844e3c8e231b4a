"""The MuJoCo robot backend: the scene of :mod:`mmtele.backends.mujoco_scene` behind the seam.

It speaks only :class:`~mmtele.seam.RobotMeasurement` and
:class:`~mmtele.seam.RobotCommand`, as the simulated robot does, so the same robot side
runs against either (:mod:`mmtele.simulation.general`). Inside, it runs what a Panda user runs at
1 kHz:

**Control.** A Cartesian impedance at the joint-torque level, after franka_ros2's
``cartesian_impedance_example_controller``::

    tau = J^T (K e - D xdot) + N (k_n (q_home - q) - d_n qdot) + c(q, qdot) + g(q)
    e = [p_target - p;  orientation error],  N = I - J^T J^{T+}

with ``K``, ``D`` the translational and rotational stiffness and damping
(:data:`STIFFNESS`, critically damped), the null-space term that keeps the elbow near the home
configuration, and the model's Coriolis and gravity (``qfrc_bias``). Positions are in the
world frame, the arm's base at the origin, as the native simulator's are; the run starts at the
scenario's ``robot.start_position``. The gripper is driven to the commanded width with the
commanded force limit, as Franka's gripper is: each finger a stiff position servo whose force
MuJoCo clamps to the limit.

**Sensors**, as on a rig:

- the flange force/torque sensor, rotated into the world frame; the robot side is given the
  wrist force after **tool compensation**: ``f = f_flange - m_hand (a_hand - g)``, with the hand's
  mass (hand and fingers) from the model and its acceleration from the arm's kinematics, so that
  the inertial estimator sees the object's load alone;
- the finger positions from the finger joints (the width is their sum);
- the finger pad's normal force: the contacts of pad 1 with the object, summed along their
  normals;

each then through the scenario's sensor bank (noise, bias, latency, resolution, range:
:mod:`mmtele.physics.sensors`), exactly as the native simulator's are.

**Before the run.** The object starts on its support, the gripper open. :meth:`MujocoRobot.
prepare` closes the gripper on it, lifts it by :data:`LIFT` and lets it settle, as a rig's
operator grasps and lifts before recording; the run then starts with the object held at
``HOME``.

**Truth.** What MuJoCo knows: the object's mass (the flex's), its centre's position and
acceleration, its ``m (a - g)`` from its vertices' accelerations, both pads' contact forces and
the width. Hunt-Crossley parameters have no truth for a flexcomp: the run's reference is a batch
least-squares fit over the whole run (:mod:`mmtele.analysis.reference_fit`).

**Speed.** A tick is one ``mj_step`` and the controller. The controller's arithmetic is a
compiled kernel (:func:`impedance_torque`): written with numpy calls it took 300 us a tick (the
orientation error alone 70 us, a 6x6 solve 36 us: each small-array call costs microseconds of
dispatch), against some 5 us compiled, which matters when MuJoCo's step is itself 100-200 us.
The profile is in ``docs/mujoco.md``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.backends.mujoco_scene import ARM_START, HOME, ObjectSpec, scene_xml
from mmtele.errors import MissingExtraError
from mmtele.models.inertial import GRAVITY_W
from mmtele.physics.sensors import Sensors, sensor_bank_step
from mmtele.record import Col
from mmtele.seam import (
    S_F1,
    S_F_WRIST,
    S_P,
    S_V,
    S_W,
    RobotBackend,
    RobotCommand,
    RobotMeasurement,
)

STIFFNESS = (3000.0, 3000.0, 3000.0, 50.0, 50.0, 50.0)
"""Cartesian stiffness [N/m, N m/rad]: translation, rotation."""
NULL_STIFFNESS = 10.0
"""Null-space stiffness towards the home configuration [N m/rad]."""
LIFT = 0.05
"""How far [m] the object is lifted off its support before the run."""
R_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
"""The end effector's orientation target: pointing down, fingers closing along world y."""
_M_STAMP, _M_P, _M_V = int(RobotMeasurement.STAMP), int(RobotMeasurement.P_EE), \
    int(RobotMeasurement.V_EE)
_M_W, _M_WDOT, _M_F_GRIP = int(RobotMeasurement.W), int(RobotMeasurement.WDOT), \
    int(RobotMeasurement.F_GRIP)
_M_S = int(RobotMeasurement.SENSORS)
_C_P, _C_V, _C_W, _C_F_MAX = (int(RobotCommand.P), int(RobotCommand.V), int(RobotCommand.W),
                              int(RobotCommand.F_MAX))
_T_F1, _T_F2, _T_W, _T_S, _T_SLIP = (int(Col.F1_TRUE), int(Col.F2_TRUE), int(Col.W_TRUE),
                                     int(Col.S_TRUE), int(Col.SLIP_TRUE))
_T_P0, _T_V0, _T_A0 = int(Col.P_EE_X_TRUE), int(Col.V_EE_X_TRUE), int(Col.A_EE_X_TRUE)
_T_AOBJ0, _T_FW0 = int(Col.A_OBJ_X_TRUE), int(Col.F_WRIST_X_TRUE)
SLIP_TOL = 0.001
"""How far [m] the object may slide along the pads from where it hung after the lift before a
tick counts as slipped (``slip_true``)."""


@njit(cache=True)
def impedance_torque(J: NDArray[np.float64], p: NDArray[np.float64], R9: NDArray[np.float64],
                     target: NDArray[np.float64], v_target: NDArray[np.float64],
                     qpos: NDArray[np.float64], qvel: NDArray[np.float64],
                     bias: NDArray[np.float64], q_home: NDArray[np.float64],
                     gains: NDArray[np.float64], tau: NDArray[np.float64]) -> None:
    """The arm's seven joint torques [N m] into ``tau[:7]``: the Cartesian impedance from the
    end effector's Jacobian ``J`` (6, 7), position ``p`` and orientation ``R9`` (row-major 3x3)
    to the ``target`` pointing down (:data:`R_DOWN`), the null-space term and the model's bias
    forces ``bias`` (Coriolis and gravity, ``qfrc_bias``). ``gains`` (14,): the stiffness (6),
    the damping (6), the null space's stiffness and damping."""
    kp, kd = gains[0:6], gains[6:12]
    k_null, d_null = gains[12], gains[13]
    e = np.empty(6)
    for i in range(3):
        e[i] = target[i] - p[i]
    # orientation error 0.5 sum_i r_i x d_i, r_i the columns of R, d_i those of R_DOWN
    e[3:] = 0.0
    for c in range(3):
        r0, r1, r2 = R9[c], R9[3 + c], R9[6 + c]
        d0, d1, d2 = R_DOWN[0, c], R_DOWN[1, c], R_DOWN[2, c]
        e[3] += 0.5 * (r1 * d2 - r2 * d1)
        e[4] += 0.5 * (r2 * d0 - r0 * d2)
        e[5] += 0.5 * (r0 * d1 - r1 * d0)
    qd = qvel[:7]
    xdot = J @ qd
    F = np.empty(6)
    for i in range(6):
        v_t = v_target[i] if i < 3 else 0.0
        F[i] = kp[i] * e[i] + kd[i] * (v_t - xdot[i])
    q_null = k_null * (q_home - qpos[:7]) - d_null * qd
    JJt = J @ J.T
    for i in range(6):
        JJt[i, i] += 1e-6
    q_null = q_null - J.T @ np.linalg.solve(JJt, J @ q_null)
    out = J.T @ F + q_null
    for i in range(7):
        tau[i] = out[i] + bias[i]


# the backend's scratch after a step (MujocoRobot._buf): both pads' normal forces, the pads'
# contact force on the object's side, the hand's a - g, the object's centre and its velocity a
# tick ago, the truth of the tick, the compensated wrist force, the flange force
B_F12, B_ON, B_AH, B_C, B_V, B_TR, B_WRIST, B_FLANGE, B_SIZE = 0, 2, 5, 8, 11, 14, 29, 32, 35
# in the truth (B_TR): both pads' forces, the width, the object's centre and acceleration, the
# hand's acceleration, the hand's force on the object
TR_F1, TR_F2, TR_W, TR_C, TR_A, TR_A_HAND, TR_F_OBJ = 0, 1, 2, 3, 6, 9, 12


@njit(cache=True)
def read_state(jp: NDArray[np.float64], jr: NDArray[np.float64], x_ee: NDArray[np.float64],
               qpos: NDArray[np.float64], qvel: NDArray[np.float64], J: NDArray[np.float64],
               st: NDArray[np.float64], buf: NDArray[np.float64], stamp: float,
               meas: NDArray[np.float64]) -> None:
    """The state at the start of a tick from MuJoCo's arrays: the end effector's Jacobian
    ``J`` (6, 7) from ``jp``, ``jr`` (``mj_jacSite``'s), ``st`` = p, v (J qdot), width, its
    rate, and the measurement's robot fields (the grip force from the last step's contacts in
    ``buf``)."""
    for i in range(3):
        for j in range(7):
            J[i, j] = jp[i, j]
            J[3 + i, j] = jr[i, j]
    for i in range(3):
        v = 0.0
        for j in range(7):
            v += J[i, j] * qvel[j]
        st[i] = x_ee[i]
        st[3 + i] = v
        meas[_M_P + i] = x_ee[i]
        meas[_M_V + i] = v
    st[6] = qpos[7] + qpos[8]
    st[7] = qvel[7] + qvel[8]
    meas[_M_STAMP] = stamp
    meas[_M_W] = st[6]
    meas[_M_WDOT] = st[7]
    meas[_M_F_GRIP] = 0.5 * (buf[B_F12] + buf[B_F12 + 1])


@njit(cache=True)
def sense_after_step(sd: NDArray[np.float64], geom_xmat: NDArray[np.float64],
          site_xmat: NDArray[np.float64], vert: NDArray[np.float64],
          qpos: NDArray[np.float64], acc: NDArray[np.float64], idx: NDArray[np.int64],
          par: NDArray[np.float64], st: NDArray[np.float64], buf: NDArray[np.float64],
          u: NDArray[np.float64]) -> None:
    """After a step: the pads' forces, the flange force, its tool compensation and the truth
    into ``buf`` (``B_*``), the sensors' true values into ``u``. ``sd``: MuJoCo's sensor data;
    ``acc``: the hand's acceleration (``mj_objectAcceleration``, angular then linear, carrying
    -g); ``idx``: the pads' contact sensors' addresses, the pads' geoms, the flange site, the
    flange force sensor's address; ``par``: the hand's mass [kg], 1 / vertices, 1 / dt [1/s];
    ``st``: the state at the start of the tick (:func:`read_state`)."""
    m_hand, inv_nvert, inv_dt = par[0], par[1], par[2]
    for i in range(3):
        buf[B_ON + i] = 0.0
    for j in range(2):
        adr, pad = idx[j], idx[2 + j]
        fn = 0.0
        for i in range(3):
            f = sd[adr + 1 + i]  # after the count of contacts found
            fn += f * geom_xmat[pad, 3 * i + 1]  # along the pad's y axis, its normal
            buf[B_ON + i] -= f
        buf[B_F12 + j] = abs(fn)
    flange, f_adr = idx[4], idx[5]
    for i in range(3):
        f = 0.0
        for c in range(3):
            f += site_xmat[flange, 3 * i + c] * sd[f_adr + c]
        buf[B_FLANGE + i] = f - buf[B_ON + i]  # the arm carries the pads' contacts too
        buf[B_AH + i] = acc[3 + i]
        buf[B_WRIST + i] = buf[B_FLANGE + i] - m_hand * acc[3 + i]  # f - m_hand (a - g)
    tr = buf[B_TR:B_TR + 15]
    tr[TR_F1], tr[TR_F2], tr[TR_W] = buf[B_F12], buf[B_F12 + 1], qpos[7] + qpos[8]
    for i in range(3):
        centre = 0.0
        for r in range(vert.shape[0]):
            centre += vert[r, i]
        centre *= inv_nvert
        v = (centre - buf[B_C + i]) * inv_dt  # backward differences, a tick late
        tr[TR_C + i] = centre
        tr[TR_A + i] = (v - buf[B_V + i]) * inv_dt
        buf[B_C + i], buf[B_V + i] = centre, v
        tr[TR_A_HAND + i] = acc[3 + i] + GRAVITY_W[i]
        tr[TR_F_OBJ + i] = -buf[B_ON + i]
        u[S_P + i] = st[i]
        u[S_V + i] = st[3 + i]
        u[S_F_WRIST + i] = buf[B_WRIST + i]
    u[S_W] = st[6]
    u[S_F1] = buf[B_F12]


@njit(cache=True)
def truth_row(buf: NDArray[np.float64], st: NDArray[np.float64], hang: float,
              row: NDArray[np.float64]) -> None:
    """A record row's truth columns from ``buf`` and the state at the start of the tick
    ``st``, as the native simulator records them; ``hang``: how far below the end effector the
    object's centre hung after the lift [m]."""
    tr = buf[B_TR:B_TR + 15]
    row[_T_F1], row[_T_F2], row[_T_W] = tr[TR_F1], tr[TR_F2], tr[TR_W]
    row[_T_S] = tr[TR_C + 1] - st[1]  # the object's shift along the closing axis
    drop = (st[2] - tr[TR_C + 2]) - hang  # how far it has slid along the pads
    row[_T_SLIP] = 1.0 if abs(drop) > SLIP_TOL else 0.0
    for i in range(3):
        row[_T_P0 + i] = st[i]
        row[_T_V0 + i] = st[3 + i]
        row[_T_A0 + i] = tr[TR_A_HAND + i]
        row[_T_AOBJ0 + i] = tr[TR_A + i]
        row[_T_FW0 + i] = tr[TR_F_OBJ + i]


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError:
        raise MissingExtraError("the MuJoCo backend needs the mujoco extra: pip install "
                                "'mmtele[mujoco]'") from None
    return mujoco


class MujocoRobot(RobotBackend):
    """The MuJoCo robot, a :class:`~mmtele.seam.RobotBackend`. ``sensors``: the
    scenario's sensor bank (from the built simulation), ``dt``: the tick [s]."""

    def __init__(self, obj: ObjectSpec, sensors: Sensors, dt: float,
                 home: tuple[float, float, float] = HOME) -> None:
        mj = _mujoco()
        self.mj = mj
        self.obj = obj
        self.dt = dt
        self.home = np.array(home, dtype=float)
        start = (home[0], home[1], home[2] - LIFT)  # the object on its support, below home
        self.m = mj.MjModel.from_xml_string(scene_xml(obj, dt, object_at=start))
        self.d = mj.MjData(self.m)
        m = self.m
        self.arm_q = np.array([m.joint(f"link{i}_joint").qposadr[0] for i in range(1, 8)])
        self.arm_v = np.array([m.joint(f"link{i}_joint").dofadr[0] for i in range(1, 8)])
        self.finger_q = np.array([m.joint(f"finger_{i}_joint").qposadr[0] for i in (1, 2)])
        self.finger_v = np.array([m.joint(f"finger_{i}_joint").dofadr[0] for i in (1, 2)])
        self.servo = np.array([m.actuator(f"finger_{i}_servo").id for i in (1, 2)])
        # the arm's joints are the model's first seven dofs and actuators, the servos the next
        # two: the step reads and writes them as slices
        assert list(self.arm_v) == list(range(7)) and list(self.arm_q) == list(range(7))
        assert list(self.servo) == [7, 8]
        self.ee = m.site("ee").id
        self.flange = m.site("flange").id
        self.hand = m.body("hand").id
        self.pads = (m.geom("pad_1").id, m.geom("pad_2").id)
        self.f_adr = m.sensor("flange_force").adr[0]
        self.contact_adr = (int(m.sensor("pad_1_contact").adr[0]),
                            int(m.sensor("pad_2_contact").adr[0]))
        hand_bodies = [b for b in range(m.nbody) if self._under(b, self.hand)]
        self.m_hand = float(sum(m.body_mass[b] for b in hand_bodies))
        self.m_obj = float(m.flex_vertbodyid.size and
                           sum(m.body_mass[b] for b in m.flex_vertbodyid))
        self.kp_diag = np.array(STIFFNESS)
        self.kd_diag = 2.0 * np.sqrt(self.kp_diag)  # critically damped, per axis
        self.d_null = 2.0 * np.sqrt(NULL_STIFFNESS)
        self.gains = np.concatenate([self.kp_diag, self.kd_diag,
                                     [NULL_STIFFNESS, self.d_null]])
        self._J = np.zeros((6, 7))
        self._e = np.zeros(6)
        self._f_max = -1.0
        self.sensors = sensors
        self.u = np.zeros(11)
        self.truth: dict[str, Any] = {}
        self._jp = np.zeros((3, m.nv))
        self._jr = np.zeros((3, m.nv))
        self._acc = np.zeros(6)
        self._buf = np.zeros(B_SIZE)  # after a step: sense_after_step's B_*
        self._idx = np.array([*self.contact_adr, *self.pads, self.flange, self.f_adr],
                             dtype=np.int64)
        self._par = np.array([self.m_hand, 1.0 / max(1, int(m.nflexvert)), 1.0 / dt])
        self._state = np.zeros(8)  # p (3), v (3), w, wdot at the start of the tick
        self._have_truth = False
        self._read_k = -1
        self._hang = 0.0
        self.lift_slide = float("nan")
        self.q_home = self._solve_home(start)
        self.d.qpos[self.arm_q] = self.q_home
        self.d.qpos[self.finger_q] = 0.5 * min(0.08, obj.width + 0.012)
        mj.mj_forward(m, self.d)

    def _under(self, b: int, root: int) -> bool:
        while b > 0:
            if b == root:
                return True
            b = int(self.m.body_parentid[b])
        return False

    # ------------------------------------------------------------------ kinematics
    def _pose_error(self, target: NDArray[np.float64]) -> NDArray[np.float64]:
        """``[p_target - p; 0.5 sum_i r_i x r_target_i]`` (6,): position and orientation
        error of the end effector."""
        d, e = self.d, self._e
        R = d.site_xmat[self.ee].reshape(3, 3)
        e[:3] = target - d.site_xpos[self.ee]
        e[3:] = 0.5 * np.cross(R.T, R_DOWN.T).sum(axis=0)
        return e

    def _jacobian(self) -> NDArray[np.float64]:
        """The end effector's Jacobian over the arm's joints (6, 7)."""
        self.mj.mj_jacSite(self.m, self.d, self._jp, self._jr, self.ee)
        J = self._J
        J[:3] = self._jp[:, :7]
        J[3:] = self._jr[:, :7]
        return J

    def _solve_home(self, at: tuple[float, float, float]) -> NDArray[np.float64]:
        """The arm's joints that put the end effector at ``HOME``, pointing down (damped
        least squares from :data:`ARM_START`)."""
        mj, m, d = self.mj, self.m, self.d
        d.qpos[self.arm_q] = ARM_START
        target = self.home
        for _ in range(200):
            mj.mj_kinematics(m, d)
            mj.mj_comPos(m, d)
            e = self._pose_error(target)
            J = self._jacobian()
            d.qpos[self.arm_q] += J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), e)
            if np.linalg.norm(e) < 1e-8:
                break
        return d.qpos[self.arm_q].copy()

    # ------------------------------------------------------------------ one step
    def _step(self, target: NDArray[np.float64], v_target: NDArray[np.float64], width: float,
              f_max: float, J: NDArray[np.float64] | None = None) -> None:
        """The impedance controller and the gripper servo for one tick, then one MuJoCo step
        (``J``: the Jacobian at this state, if already computed)."""
        mj, m, d = self.mj, self.m, self.d
        impedance_torque(self._jacobian() if J is None else J, d.site_xpos[self.ee],
                         d.site_xmat[self.ee],
                         target, v_target, d.qpos, d.qvel, d.qfrc_bias, self.q_home,
                         self.gains, d.ctrl)
        d.ctrl[7] = d.ctrl[8] = 0.5 * min(max(width, 0.0), 0.08)
        fm = min(max(f_max, 0.0), 70.0)
        if fm != self._f_max:  # the gripper's force limit: MuJoCo clamps the servo to it
            m.actuator_forcerange[7:9] = (-fm, fm)
            self._f_max = fm
        mj.mj_step(m, d)

    def prepare(self, width: float, f_max: float, reach_s: float = 1.0, close_s: float = 0.8,
                lift_s: float = 1.0, settle_s: float = 0.7) -> None:
        """Grasp the object from its support and lift it to the start position before the run:
        down to it with the gripper open, close to ``width`` with the force limit ``f_max``,
        lift by :data:`LIFT`, settle."""
        start = self.home - np.array([0.0, 0.0, LIFT])  # where the object rests
        zero = np.zeros(3)
        open_w = min(0.08, self.obj.width + 0.012)
        n = int(reach_s / self.dt)
        for i in range(n):
            s = (i + 1) / n
            self._step(self.home + (start - self.home) * (3 * s**2 - 2 * s**3), zero, open_w,
                       f_max)
        for _ in range(int(close_s / self.dt)):
            self._step(start, zero, width, f_max)
        d = self.d
        grasped = float(d.site_xpos[self.ee][2] - d.flexvert_xpos.mean(axis=0)[2])
        n = int(lift_s / self.dt)
        for i in range(n):
            s = (i + 1) / n
            p = start + np.array([0.0, 0.0, LIFT * (3 * s**2 - 2 * s**3)])
            self._step(p, zero, width, f_max)
        for _ in range(int(settle_s / self.dt)):
            self._step(self.home, zero, width, f_max)
        buf = self._buf
        self._sense()
        buf[B_C:B_C + 3] = d.flexvert_xpos.mean(axis=0)  # the differences start at rest here
        buf[B_V:B_V + 3] = 0.0
        self._have_truth = False
        self._hang = float(d.site_xpos[self.ee][2] - buf[B_C + 2])
        self.lift_slide = self._hang - grasped  # how far it slid down the pads in the lift [m]

    # ------------------------------------------------------------------ the seam
    def read(self, k: int, meas: NDArray[np.float64]) -> None:
        """The robot's state at the start of tick ``k`` (the Jacobian computed here serves the
        tick's control too: the state does not change until the step)."""
        d = self.d
        self.mj.mj_jacSite(self.m, d, self._jp, self._jr, self.ee)
        read_state(self._jp, self._jr, d.site_xpos[self.ee], d.qpos, d.qvel, self._J,
                   self._state, self._buf, k * self.dt, meas)
        self._read_k = k

    def write(self, k: int, cmd: NDArray[np.float64], meas: NDArray[np.float64]) -> None:
        """Follow ``cmd`` for tick ``k``; the tick's sensor samples into ``meas``."""
        if self._read_k != k:  # a caller that did not read first: the state for this tick
            self.read(k, np.zeros(RobotMeasurement.N))
        self._step(cmd[_C_P:_C_P + 3], cmd[_C_V:_C_V + 3], cmd[_C_W], cmd[_C_F_MAX],
                   self._J)
        self._sense()
        s, u = self.sensors, self.u
        sensor_bank_step(k, u, s, s.noise[k % s.noise.shape[0]], meas[_M_S:_M_S + u.shape[0]])

    # ------------------------------------------------------------------ sensing
    def _sense(self) -> None:
        """After a step, what the sensors and the truth see (:func:`sense_after_step`).

        The pads' forces come from MuJoCo's ``contact`` sensors (``reduce="netforce"``: the
        net force of a pad's contacts in the world frame, as the pad exerts it on the object),
        which MuJoCo computes in its step; a loop over the contacts in Python took 300 us a
        tick. MuJoCo's ``force`` sensor at the flange leaves out contacts with a flex (it sums
        ``cfrc_ext``, which holds none of them), so the pads' contacts are added to it: the arm
        carries them. The hand's acceleration is what an accelerometer on it would read, from
        the arm's kinematics (``mj_objectAcceleration`` after ``mj_rnePostConstraint``);
        MuJoCo's accelerations carry -g (its world body accelerates at -g), so the tool
        compensation ``f_flange - m_hand acc`` is ``f_flange - m_hand (a - g)``."""
        mj, m, d = self.mj, self.m, self.d
        mj.mj_rnePostConstraint(m, d)
        mj.mj_objectAcceleration(m, d, mj.mjtObj.mjOBJ_BODY, self.hand, self._acc, 0)
        sense_after_step(d.sensordata, d.geom_xmat, d.site_xmat, d.flexvert_xpos, d.qpos,
                         self._acc, self._idx, self._par, self._state, self._buf, self.u)
        self._have_truth = True

    @property
    def wrist_force(self) -> NDArray[np.float64]:
        """The flange force after tool compensation [N, world]: the hand's force on what it
        holds, after the last step."""
        return self._buf[B_WRIST:B_WRIST + 3].copy()

    @property
    def object_acceleration(self) -> NDArray[np.float64]:
        """The object's centre's acceleration [m/s^2, world], a backward second difference of
        its vertices' mean (a tick late)."""
        return self._buf[B_TR + TR_A:B_TR + TR_A + 3].copy()

    def record_truth(self, rec: NDArray[np.float64], r: int) -> None:
        """Row ``r``'s truth columns, what MuJoCo knows (the Hunt-Crossley columns stay NaN:
        a flexcomp has no such parameters; the analysis fits its reference)."""
        if self._have_truth:
            truth_row(self._buf, self._state, self._hang, rec[r])

    def object_mass(self) -> float:
        """The object's mass [kg]: the sum of its flex's vertex bodies."""
        return self.m_obj


__all__ = ["LIFT", "STIFFNESS", "MujocoRobot"]
