"""The scenario's schema: every block's keys, their units, ranges and defaults, and the checks
that tie them together. Unknown keys and out-of-range values are rejected with a message that
names the key, the value and what would be valid (:mod:`mmtele.scenario.loading` turns it into a
:class:`~mmtele.errors.ScenarioError`).

Defaults are the thesis's setup (docs/design.md, "The remote environment"): a 305 g Dragon Skin 30
block 60 mm wide with ``K = 8e4 N/m^1.5``, ``B = 2.4e4``, ``n = 1.5`` (plausible values, not
measurements), a Franka-like end effector and gripper, and omega.7-like device limits. """

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from mmtele.units import (
    Acceleration,
    Angle,
    Force,
    Frequency,
    Length,
    Mass,
    Pressure,
    Stiffness,
    Time,
    Velocity,
)


class _Strict(BaseModel):
    # a NaN or infinite value in a scenario is a mistake, never a setting: refused by name
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# --------------------------------------------------------------------------- object
class RelaxBranch(_Strict):
    """One relaxing (Maxwell) branch of the contact, in parallel with its elastic branch
    (:mod:`mmtele.models.relaxing`): a spring of stiffness ``k`` [N/m] in series with a dashpot,
    relaxing with time constant ``tau`` [s]. A step squeeze ``dx`` adds ``k dx`` to the force,
    which decays as ``exp(-t / tau)``. Soft materials relax over 0.2-10 s."""

    k: Stiffness = Field(gt=0.0, le=1e7)
    tau: Time = Field(ge=0.05, le=100.0)


class ContactConfig(_Strict):
    """The finger-object contact. Hunt-Crossley: ``K`` [N/m^n], ``B`` [N s/m^(n+1)], ``n``;
    Kelvin-Voigt: ``K`` [N/m] and ``B`` [N s/m], ``n`` unused. ``relax``: up to two relaxing
    branches in parallel (none: the object does not relax)."""

    model: Literal["hunt_crossley", "kelvin_voigt"] = "hunt_crossley"
    K: float = Field(8.0e4, gt=0.0, le=1e10)
    B: float = Field(2.4e4, ge=0.0, le=1e10)
    n: float = Field(1.5, ge=1.0, le=3.0)
    relax: list[RelaxBranch] = Field([], max_length=2)


class FrictionConfig(_Strict):
    """Friction carry across the closing axis: a stiff, damped spring that slips above
    ``mu (F1 + F2)``. Dragon Skin on aluminium fingers: mu about 0.8 (silicone rubbers 0.6-1.2)."""

    mu: float = Field(0.8, gt=0.0, le=5.0)
    stiffness: float = Field(2.0e4, gt=0.0, le=1e8, description="[N/m]")
    damping: float = Field(20.0, ge=0.0, le=1e5, description="[N s/m]")


class ObjectChange(_Strict):
    """A step change of the object at time ``at``: the contact parameters given are replaced."""

    at: Time = Field(gt=0.0)
    K: float | None = Field(None, gt=0.0, le=1e10)
    B: float | None = Field(None, ge=0.0, le=1e10)
    n: float | None = Field(None, ge=1.0, le=3.0)


class MujocoObjectConfig(_Strict):
    """The object as the MuJoCo backend models it (mmtele.backends.mujoco_scene): a flexcomp
    block ``object.width`` along the closing axis, ``depth`` by ``height``, of linear elasticity
    (Young's modulus, Poisson ratio, damping as a time constant), ``count`` vertices per edge (2,
    the default, runs at about real time on a 2-core machine; 3 is finer and three times
    slower), and the pads' friction with it."""

    depth: Length = Field(0.040, gt=0.005, le=0.3)
    height: Length = Field(0.040, gt=0.005, le=0.3)
    young: Pressure = Field(1.0e5, gt=1e3, le=1e9, description="Young's modulus [Pa]")
    poisson: float = Field(0.45, ge=0.0, lt=0.5)
    damping: Time = Field(0.002, ge=0.0, le=1.0, description="flex damping [s]")
    count: int = Field(2, ge=2, le=6, description="vertices per edge")
    friction: float = Field(1.2, gt=0.0, le=5.0)


class ObjectConfig(_Strict):
    mass: Mass = Field(0.305, gt=0.0, le=50.0)
    width: Length = Field(0.060, gt=0.0, le=0.5)
    mujoco: MujocoObjectConfig = MujocoObjectConfig()
    contact: ContactConfig = ContactConfig()
    shift: bool = Field(True, description="may the object shift along the closing axis")
    friction: FrictionConfig = FrictionConfig()
    changes: list[ObjectChange] = []


# --------------------------------------------------------------------------- robot
class GripperConfig(_Strict):
    """Franka Hand: 0.05 m/s per finger (0.1 m/s in width), 70 N continuous grasp force."""

    gain: float = Field(40.0, gt=0.0, le=1e4, description="servo gain [1/s]")
    speed_max: Velocity = Field(0.1, gt=0.0, le=10.0)
    force_max: Force = Field(70.0, gt=0.0, le=1e4)


class FrankaConfig(_Strict):
    """A Franka robot through pylibfranka (``robot.backend: franka``, the franka extra;
    ``mmtele.backends.franka``). The arm follows the robot side's target as a Cartesian pose
    under its own Cartesian impedance (``impedance``: translational [N/m] and rotational
    [N m/rad] stiffness), through a limiter of ``speed_max`` and ``acceleration_max``; it comes
    to rest if the robot side writes nothing for ``stale_after``. The collision thresholds
    (``collision_torque`` per joint [N m], ``collision_force`` per Cartesian axis [N], lower and
    upper alike) are franka_ros's defaults. ``realtime: enforce`` refuses a host without a
    real-time kernel, as libfranka does; ``ignore`` is for a simulator (franky-sim). The gripper
    moves when the target width changes by more than ``grip_deadband``, at ``grip_speed``."""

    ip: str = Field("127.0.0.1", min_length=1, max_length=253,
                    pattern=r"^[A-Za-z0-9][A-Za-z0-9.:-]*$")
    realtime: Literal["enforce", "ignore"] = "enforce"
    impedance: tuple[Stiffness, Stiffness] = (3000.0, 300.0)
    collision_torque: tuple[float, float, float, float, float, float, float] = (
        20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)
    collision_force: tuple[float, float, float, float, float, float] = (
        20.0, 20.0, 20.0, 25.0, 25.0, 25.0)
    speed_max: Velocity = Field(0.5, gt=0.0, le=1.7)
    acceleration_max: Acceleration = Field(5.0, gt=0.0, le=13.0)
    stale_after: Time = Field(0.05, gt=0.0, le=1.0)
    grip_deadband: Length = Field(0.0005, ge=0.0, le=0.01)
    grip_speed: Velocity = Field(0.05, gt=0.0, le=0.1)

    @model_validator(mode="after")
    def _positive(self) -> FrankaConfig:
        if min(self.collision_torque) <= 0.0 or min(self.collision_force) <= 0.0:
            raise ValueError("collision thresholds must be > 0")
        if not (0.0 < self.impedance[0] <= 3000.0 and 0.0 < self.impedance[1] <= 300.0):
            raise ValueError(f"impedance {list(self.impedance)} must be within (0, 3000] N/m "
                             "and (0, 300] N m/rad, the robot's own limits")
        return self


class PlaybackConfig(_Strict):
    """``robot.backend: playback`` (:mod:`mmtele.backends.playback`): the recording whose
    measurements the live robot side takes tick by tick, a Parquet time series (a run folder's
    ``timeseries.parquet``, a live robot side's ``robot.parquet``) or a run folder."""

    file: str | None = Field(None, min_length=1, max_length=4096,
                             description="the recording to play back")


class RobotConfig(_Strict):
    """A Cartesian end effector under a passive PD tracking controller. 3 kg of apparent mass and
    1500 N/m are typical of a Franka Panda in Cartesian impedance control; ``kd`` defaults to
    critical damping of the end effector alone."""

    ee_mass: Mass = Field(3.0, gt=0.0, le=100.0)
    kp: float = Field(1500.0, gt=0.0, le=1e6, description="[N/m]")
    kd: float | None = Field(None, ge=0.0, le=1e5, description="[N s/m]; None: critical")
    start_position: tuple[Length, Length, Length] = (0.45, 0.0, 0.35)
    gripper: GripperConfig = GripperConfig()
    backend: Literal["sim", "mujoco", "franka", "playback"] = Field(
        "sim", description="the robot the robot side runs against: mmtele's simulated plant "
        "(sim), a Franka Panda with its hand and a flexcomp object in MuJoCo (mujoco, the "
        "mujoco extra), a Franka robot through libfranka (franka, the franka extra), or a "
        "recording played back (playback, robot.playback.file)")
    franka: FrankaConfig = FrankaConfig()
    playback: PlaybackConfig = PlaybackConfig()

    @property
    def kd_value(self) -> float:
        return self.kd if self.kd is not None else 2.0 * math.sqrt(self.kp * self.ee_mass)


# --------------------------------------------------------------------------- sensors
class _SensorBase(_Strict):
    rate: Frequency = Field(1000.0, gt=0.0, le=1e5)
    latency: Time = Field(0.001, ge=0.0, le=1.0)


class ScalarSensorConfig(_SensorBase):
    """One channel: ``noise`` is the white-noise standard deviation, ``bias`` a constant offset,
    ``resolution`` the quantum (0: none), ``range`` the saturation limits, all in the sensor's
    unit (N, m or m/s)."""

    noise: float = Field(0.0, ge=0.0)
    bias: float = 0.0
    resolution: float = Field(0.0, ge=0.0)
    range: tuple[float, float] = (-1e9, 1e9)

    @model_validator(mode="after")
    def _range_ordered(self) -> ScalarSensorConfig:
        if not self.range[0] < self.range[1]:
            raise ValueError(f"range must be [lo, hi] with lo < hi, got {list(self.range)}")
        return self


class FingerForceConfig(ScalarSensorConfig):
    """The finger force, from the robot backend (``source: backend``: the simulated pad, MuJoCo's
    pads) or from a ROS 2 topic (``source: ros2``: the ``field`` of the messages on ``topic``,
    times ``scale``, through the ros2 extra), the way a fingertip force/torque sensor publishes
    it. A topic silent for ``stale_after`` gives no sample, which the robot side's gate refuses:
    the estimators hold. A Franka Hand measures no finger force, so the franka backend needs
    the topic."""

    source: Literal["backend", "ros2"] = "backend"
    topic: str = Field("/force_sensor_ros/Force", pattern=r"^/?[A-Za-z][A-Za-z0-9_/]*$")
    msgtype: str = Field("geometry_msgs/msg/WrenchStamped",
                         pattern=r"^[A-Za-z0-9_]+/msg/[A-Za-z0-9_]+$")
    field: str = Field("wrench.force.z", pattern=r"^[A-Za-z_][A-Za-z0-9_.]*$")
    scale: float = Field(1.0, ge=-1e6, le=1e6)
    stale_after: Time = Field(0.05, gt=0.0, le=10.0)

    @model_validator(mode="after")
    def _scaled(self) -> FingerForceConfig:
        if self.scale == 0.0:
            raise ValueError("scale must not be 0")
        return self


class VectorSensorConfig(_SensorBase):
    """Three channels (world x, y, z) sharing rate and latency; as :class:`ScalarSensorConfig`
    with ``noise`` and ``bias`` per axis."""

    noise: tuple[float, float, float] = Field((0.0, 0.0, 0.0))
    bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    resolution: float = Field(0.0, ge=0.0)
    range: tuple[float, float] = (-1e9, 1e9)

    @model_validator(mode="after")
    def _checks(self) -> VectorSensorConfig:
        if any(s < 0.0 for s in self.noise):
            raise ValueError(f"noise must be >= 0 on every axis, got {list(self.noise)}")
        if not self.range[0] < self.range[1]:
            raise ValueError(f"range must be [lo, hi] with lo < hi, got {list(self.range)}")
        return self


class SensorsConfig(_Strict):
    """Defaults and their sources:

    - finger force: ATI Mini40 (SI-40-2) on finger 1, its normal axis: range +-120 N,
      resolution 1/200 N, noise about 0.01 N, at 1 kHz
      through its Net F/T box (1 ms).
    - grip width: Franka Hand finger encoders, about 1e-5 m resolution; reported here at 1 kHz.
    - end-effector pose and twist: Franka joint encoders through the forward kinematics,
      1 kHz, noise 1e-5 m and 5e-4 m/s.
    - wrist wrench: the force the hand applies to the object, from a wrist F/T sensor; 1 kHz,
      noise 0.03 N per axis (calibrated against the thesis's figures, docs/calibration.md),
      no bias unless a scenario sets one.
    """

    finger_force: FingerForceConfig = FingerForceConfig(
        noise=0.01, resolution=0.005, range=(-120.0, 120.0))
    grip_width: ScalarSensorConfig = ScalarSensorConfig(
        noise=2e-6, resolution=1e-5, range=(0.0, 0.08))
    ee_pose: VectorSensorConfig = VectorSensorConfig(noise=(1e-5, 1e-5, 1e-5))
    ee_twist: VectorSensorConfig = VectorSensorConfig(noise=(5e-4, 5e-4, 5e-4))
    wrist_wrench: VectorSensorConfig = VectorSensorConfig(
        noise=(0.03, 0.03, 0.03), range=(-100.0, 100.0))

    @model_validator(mode="before")
    @classmethod
    def _start_from_the_defaults(cls, data: Any) -> Any:
        """A sensor given in part keeps its documented defaults for the rest: ``wrist_wrench:
        {bias: [...]}`` changes the bias, not the noise to zero."""
        if not isinstance(data, dict):
            return data
        out = dict(data)
        for name, field in cls.model_fields.items():
            given = out.get(name)
            if isinstance(given, dict) and isinstance(field.default, BaseModel):
                out[name] = {**field.default.model_dump(), **given}
        return out


# --------------------------------------------------------------------------- signals, estimation
class SignalsConfig(_Strict):
    """The thesis's pre-processing: a low-pass on position, velocity and force, and
    acceleration as low-pass(d/dt(low-pass(velocity))).

    ``force_stages`` is how many of those low-pass stages the wrist force passes before the
    inertial regression. The thesis filters the force "to compensate for any phase lags"
    (its Appendix C.2.2); two stages match the acceleration chain's lag, which is that intent.
    One stage leaves the acceleration one filter's group delay (about 22 ms at 10 Hz) behind
    the force, a phase error that grows with frequency."""

    cutoff: Frequency = Field(10.0, gt=0.0)
    order: int = Field(2, ge=1, le=8)
    force_stages: int = Field(2, ge=1, le=2)


class _RobustCoreConfig(_Strict):
    """Settings of the information-form core (mmtele.estimation.info_rls), unused by ``thesis``:
    ``tol`` is the relative standard deviation at which a parameter is reported identifiable,
    ``tol_step`` the scaled standard deviation above which a direction is held, ``dead_zone`` in
    multiples of the noise, ``noise`` the measurement noise the bounds assume (None: the sensor's
    white noise), ``reset_threshold`` the mean normalised squared error that signals a change of
    the object and resets the information."""

    tol: float = Field(0.05, gt=0.0, le=10.0)
    tol_step: float = Field(0.5, gt=0.0, le=100.0)
    dead_zone: float = Field(0.0, ge=0.0, le=10.0)
    noise: float | None = Field(None, gt=0.0)
    reset_threshold: float = Field(100.0, gt=1.0, description="change detection, (e/sigma)^2")


class FlexibleEstimatorConfig(_RobustCoreConfig):
    """The flexible estimator: the thesis's log-linear single-stage RLS (``thesis``), recursive
    Gauss-Newton on the force (``gauss_newton``), the double-stage method (``double_stage``) or
    a Kelvin-Voigt RLS (``kelvin_voigt``), or a bank of Gauss-Newton estimators of Hunt-Crossley
    with one relaxing branch (``relaxing``, mmtele.estimation.relaxing), or the last three side
    by side with the one in use chosen online by its out-of-sample predictions (``select``,
    mmtele.estimation.selection); its initial guess (the
    thesis's by default), and for the robust methods the physical range of ``n``, the trust
    region and width refinement."""

    method: Literal["thesis", "gauss_newton", "double_stage", "kelvin_voigt", "relaxing",
                    "select"] = "thesis"
    K0: float = Field(50.0, gt=0.0)
    B0: float = Field(5.0, ge=0.0)
    n0: float = Field(1.3, gt=0.0, le=5.0)
    P0: float = Field(100.0, gt=0.0)
    forgetting: float = Field(0.9998, gt=0.0, le=1.0)
    width: Length | None = Field(
        None, gt=0.0, description="object width the estimator assumes [m]; None: the true one")
    refine_width: bool = Field(False, description="gauss_newton: estimate the width online")
    shift_compensation: Literal["auto", "none", "wrist", "inertial"] = Field(
        "auto", description="remove the object's shift load -m a_y/2 from the finger force, "
        "with the inertial estimate (inertial) or the wrist sensor (wrist); auto: inertial for "
        "the robust methods, none for the thesis's")
    n_range: tuple[float, float] = Field(
        (0.5, 2.5), description="the exponent's physical range: wide enough for the soft "
        "materials a gripper holds (a MuJoCo flexcomp's batch reference has n = 0.78-0.93)")
    step_max: float = Field(0.25, gt=0.0, description="trust region, scaled units per tick")

    @property
    def shift_compensation_used(self) -> str:
        if self.shift_compensation == "auto":
            return "none" if self.method == "thesis" else "inertial"
        return self.shift_compensation

    @model_validator(mode="after")
    def _ranges(self) -> FlexibleEstimatorConfig:
        lo, hi = self.n_range
        if not 0.0 < lo < hi <= 5.0:
            raise ValueError(f"n_range must satisfy 0 < lo < hi <= 5, got {list(self.n_range)}")
        if self.method != "thesis" and not lo <= self.n0 <= hi:
            raise ValueError(f"n0 = {self.n0} must lie in n_range {list(self.n_range)}")
        if self.refine_width and self.method != "gauss_newton":
            raise ValueError("refine_width needs method gauss_newton")
        if self.shift_compensation not in ("auto", "none") and self.method == "thesis":
            raise ValueError("shift_compensation is for the robust methods; the thesis's "
                             "estimator is kept as it was")
        return self


class InertialEstimatorConfig(_RobustCoreConfig):
    """The inertial estimator: the thesis's per-axis RLS (``thesis``) or one mass from all three
    axes with a sensor bias per axis (``mass_bias``); its initial guess, and for ``mass_bias`` the
    excitation gate on the acceleration."""

    method: Literal["thesis", "mass_bias"] = "thesis"
    m0: Mass = Field(0.5, gt=0.0, description="initial mass [kg]: a stated prior, never the "
                     "object's (the paper scenario sets the thesis's own guess, 305 g)")
    P0: float = Field(1.0, gt=0.0)
    forgetting: float = Field(0.9998, gt=0.0, le=1.0)
    bias: bool = True
    accel_gate: float = Field(0.01, ge=0.0, le=10.0, description="[m/s^2]")
    m_max: Mass = Field(100.0, gt=0.0)


class BesideConfig(_Strict):
    """A second set of estimators that the robot side runs beside the first on the same
    samples, for comparison only: its parameters are recorded, never sent (mmtele.simulation.
    beside). By default mmtele's own robust pair."""

    flexible: FlexibleEstimatorConfig = FlexibleEstimatorConfig(method="gauss_newton")
    inertial: InertialEstimatorConfig = InertialEstimatorConfig(method="mass_bias")


class EstimationConfig(_Strict):
    flexible: FlexibleEstimatorConfig = FlexibleEstimatorConfig()
    inertial: InertialEstimatorConfig = InertialEstimatorConfig()
    beside: BesideConfig | None = Field(
        None, description="a second set of estimators over the same samples, recorded beside "
        "the first for the report (null: none)")
    packet_rate: Frequency = Field(100.0, gt=0.0, description="parameter packets per second")


class BurstLossConfig(_Strict):
    """Gilbert-Elliott bursty loss: good to bad with ``p_gb`` per packet, back with ``p_bg``,
    losing ``loss`` of the packets in the bad state (the link's ``loss`` applies in the good)."""

    p_gb: float = Field(gt=0.0, lt=1.0)
    p_bg: float = Field(gt=0.0, le=1.0)
    loss: float = Field(1.0, ge=0.0, le=1.0)


class OutageConfig(_Strict):
    """A link outage: every packet sent in ``[start, start + duration)`` is lost."""

    start: Time = Field(ge=0.0)
    duration: Time = Field(gt=0.0)


class LinkConfig(_Strict):
    """One direction of the network (mmtele.channel.network): a one-way delay that may vary
    slowly (``vary`` amplitude over ``vary_period``) and jitter (``jitter``, a standard deviation),
    loss (independent, or bursty with ``burst``), duplication, and a bandwidth cap ``rate`` in
    packets per second with a queue of at most ``queue``."""

    delay: Time = Field(0.05, ge=0.0, le=10.0)
    vary: Time = Field(0.0, ge=0.0, le=10.0)
    vary_period: Time = Field(10.0, gt=0.0)
    jitter: Time = Field(0.0, ge=0.0, le=10.0)
    loss: float = Field(0.0, ge=0.0, lt=1.0)
    burst: BurstLossConfig | None = None
    duplicate: float = Field(0.0, ge=0.0, lt=1.0)
    rate: Frequency | None = Field(None, gt=0.0, description="packets per second; None: no cap")
    queue: Time = Field(0.1, ge=0.0, le=10.0)
    outage: OutageConfig | None = None

    @model_validator(mode="after")
    def _delay_stays_positive(self) -> LinkConfig:
        if self.vary > self.delay:
            raise ValueError(f"vary ({self.vary} s) must not exceed delay ({self.delay} s): "
                             "the delay would go negative")
        return self


class ChannelConfig(_Strict):
    """Both directions of the network, the receivers' age limit, and the parameter packets'
    optional perceptual deadband (a Weber fraction, with a keep-alive)."""

    forward: LinkConfig = LinkConfig()
    backward: LinkConfig = LinkConfig()
    max_age: Time = Field(5.0, gt=0.0, le=60.0, description="older packets are late: dropped")
    deadband: float | None = Field(None, gt=0.0, lt=1.0, description="Weber fraction")
    keepalive: Time = Field(0.5, gt=0.0, le=60.0)


# --------------------------------------------------------------------------- operator side
class MotionSegmentConfig(_Strict):
    start: Time = Field(ge=0.0)
    duration: Time = Field(gt=0.0)
    frequency: Frequency = Field(gt=0.0, le=20.0)
    amplitude: tuple[Length, Length] = Field(description="along x and y [m]")
    phase: tuple[float, float] = Field((0.0, 0.0), description="along x and y [rad]")
    ramp: Time = Field(1.0, ge=0.0)

    @model_validator(mode="after")
    def _amplitude(self) -> MotionSegmentConfig:
        if any(abs(a) > 1.0 for a in self.amplitude):
            raise ValueError(f"amplitude must be within 1 m per axis, got {list(self.amplitude)}")
        return self


class GripSegmentConfig(_Strict):
    """A grip segment: ``sine`` squeezes and releases at ``frequency`` around the held width;
    ``hold`` squeezes by ``amplitude`` over ``ramp``, holds it to the segment's end and releases
    over ``ramp`` (a step held, for an object that relaxes)."""

    start: Time = Field(ge=0.0)
    duration: Time = Field(gt=0.0)
    shape: Literal["sine", "hold"] = "sine"
    frequency: Frequency | None = Field(None, gt=0.0, le=20.0, description="sine only")
    amplitude: Length = Field(gt=0.0, le=0.05, description="width amplitude [m]")
    ramp: Time = Field(1.0, ge=0.0)

    @model_validator(mode="after")
    def _frequency(self) -> GripSegmentConfig:
        if self.shape == "sine" and self.frequency is None:
            raise ValueError("a sine grip segment needs a frequency")
        if self.shape == "hold" and self.frequency is not None:
            raise ValueError("a hold grip segment has no frequency (it squeezes once)")
        return self


class OperatorScriptConfig(_Strict):
    """The scripted operator: motion segments and the grip."""

    motion: list[MotionSegmentConfig] = []
    hold_width: Length = Field(0.054, gt=0.0, le=0.08, description="held gripper width [m]")
    grip: list[GripSegmentConfig] = []


class HandConfig(_Strict):
    """The operator's hand on the device (mmtele.operator.coupling): handle and gripper masses with
    the hand's share, the hand's and fingers' impedance, the virtual coupling to the proxy, and
    the rate [1/s] at which rendered parameters may follow new ones."""

    handle_mass: Mass = Field(0.3, gt=0.0, le=10.0)
    stiffness: float = Field(400.0, gt=0.0, le=1e4, description="[N/m]")
    damping: float = Field(5.0, ge=0.0, le=1e3, description="[N s/m]")
    grip_mass: Mass = Field(0.02, gt=0.0, le=1.0)
    grip_stiffness: float = Field(300.0, gt=0.0, le=1e4, description="[N/m]")
    grip_damping: float = Field(2.0, ge=0.0, le=1e3, description="[N s/m]")
    correction: float = Field(2000.0, ge=0.0, le=1e6, description="hand's integral [N/(m s)]")
    grip_correction: float = Field(5000.0, ge=0.0, le=1e6, description="fingers' [N/(m s)]")
    coupling_stiffness: float = Field(300.0, gt=0.0, le=1e5, description="[N/m]")
    coupling_damping: float = Field(19.0, ge=0.0, le=1e4, description="[N s/m]")
    update_rate: float = Field(1.0, gt=0.0, le=1000.0, description="[1/s]")
    unsure_rate: float = Field(0.2, ge=0.0, le=1.0, description="fraction of update_rate for "
                               "a sub-model the packet flags as not identifiable")


class DfrConfig(_Strict):
    """Direct force reflection's damping injection at the device (mmtele.baselines.architectures),
    designed so the loop is passive at zero network delay."""

    damping_hand: float = Field(10.0, ge=0.0, le=1e3, description="[N s/m]")
    damping_grip: float = Field(10.0, ge=0.0, le=1e3, description="[N s/m]")
    force_cutoff: Frequency = Field(20.0, gt=0.0, le=1e4, description="the reflected forces' "
                                    "first-order low-pass (also TDPA's) [Hz]")


class WaveConfig(_Strict):
    """Wave variables' impedances (mmtele.baselines.architectures)."""

    hand_impedance: float = Field(20.0, gt=0.0, le=1e4, description="[N s/m]")
    grip_impedance: float = Field(5.0, gt=0.0, le=1e4, description="[N s/m]; above m/h of the "
                                  "device's gripper (20 N s/m) its rendering turns unstable")
    grip_damping: float = Field(10.0, ge=0.0, le=1e4, description="[N s/m] added to the "
                                "gripper's measured effort at the robot side")
    filter: Frequency = Field(50.0, gt=0.0, le=1e4, description="the arriving waves' "
                              "first-order low-pass, passive since its gain is at most 1 [Hz]")


class DeviceConfig(_Strict):
    """The operator's haptic device. ``sim``: the scripted hand of ``operator`` on a simulated
    device; ``omega``: a Force Dimension omega.7 (or sigma.7, lambda.7) through its SDK
    (``mmtele.backends.omega``, the omega extra and Force Dimension's own SDK library). The
    device's frame (x towards the operator, y to the operator's right, z up) maps to the robot's
    world frame by a turn of ``yaw`` about z and the motion scale ``scale``, its centre to
    ``origin`` (None: ``robot.start_position``); the gripper's gap to the robot's grip width by
    ``grip_offset + grip_scale * gap``. The handle's acceleration, which the SDK does not give, is
    the velocity's derivative through a first-order low-pass at ``accel_cutoff``."""

    backend: Literal["sim", "omega"] = Field("sim", description="sim, or a Force Dimension "
                                             "device (omega)")
    scale: float = Field(1.0, gt=0.0, le=100.0, description="robot m per device m")
    yaw: Angle = Field(math.pi, ge=-2.0 * math.pi, le=2.0 * math.pi,
                       description="device frame to robot frame, about z [rad]; 180 deg: "
                       "the operator faces the same way as the robot")
    origin: tuple[Length, Length, Length] | None = None
    grip_scale: float = Field(2.0, gt=0.0, le=100.0, description="robot m of width per m of gap")
    grip_offset: Length = Field(0.0, ge=-0.2, le=0.2)
    accel_cutoff: Frequency = Field(30.0, gt=0.0, le=500.0)


class OperatorSideConfig(_Strict):
    """omega.7-like device limits, the force scales between robot and device, and the link-loss
    fade: when the newest parameters are older than ``link_timeout`` the forces fade out over
    ``fade_time``, and back in when parameters arrive again. ``link_timeout`` None: the backward
    delay and jitter, the longest gap between packets (the keep-alive with a deadband) and
    100 ms of margin."""

    grip_force_scale: float = Field(2.0, gt=0.0, description="robot finger N per device N")
    hand_force_scale: float = Field(1.0, gt=0.0, description="robot wrist N per device N")
    grip_force_limit: Force = Field(8.0, gt=0.0, le=100.0)
    hand_force_limit: Force = Field(12.0, gt=0.0, le=100.0)
    link_timeout: Time | None = Field(None, gt=0.0, le=60.0)
    fade_time: Time = Field(0.5, gt=0.0, le=10.0)
    grip_force_rate_max: float = Field(
        200.0, gt=0.0, le=1e5, description="[N/s] the most the device gripper force changes per "
        "second (0.2 N per 1 ms tick), whatever the loop did before it: a stall, a late packet")
    hand_force_rate_max: float = Field(
        300.0, gt=0.0, le=1e5, description="[N/s] the same for each axis of the handle force")
    render_shift: bool = Field(
        True, description="render on the gripper the object's shift load -m_hat a_y / 2 "
        "(inertial model, handle acceleration) beside the contact model (operator: position)")
    operator: Literal["position", "hand"] = Field(
        "position", description="position: the script drives the device exactly; hand: a hand "
        "impedance follows the script and feels the rendered forces")
    hand: HandConfig = HandConfig()
    architecture: Literal["mmt", "dfr", "wave", "tdpa"] = Field(
        "mmt", description="mmt: model-mediated; the classic baselines: dfr (direct force "
        "reflection), wave (wave variables), tdpa (time-domain passivity); they need a hand")
    dfr: DfrConfig = DfrConfig()
    wave: WaveConfig = WaveConfig()
    device: DeviceConfig = DeviceConfig()

    @model_validator(mode="after")
    def _the_fade_fits_the_slew_limit(self) -> OperatorSideConfig:
        # the fade's steepest slope is 15/8 of its mean (the quintic's at alpha 1/2): a slew limit
        # below it would stretch the fade past fade_time, and the loss account would lie
        for key, limit in (("grip", self.grip_force_limit), ("hand", self.hand_force_limit)):
            need = 1.875 * limit / self.fade_time
            if getattr(self, f"{key}_force_rate_max") < need:
                raise ValueError(
                    f"operator_side.{key}_force_rate_max: a fade from {limit:g} N in "
                    f"{self.fade_time * 1e3:g} ms moves up to {need:.0f} N/s; give at least that "
                    "or a longer operator_side.fade_time")
        return self

    @model_validator(mode="after")
    def _baselines_need_a_hand(self) -> OperatorSideConfig:
        if self.architecture != "mmt" and self.operator != "hand":
            raise ValueError(f"operator_side.architecture: {self.architecture} closes the force "
                             "loop through the operator; it needs operator_side.operator: hand")
        return self


# --------------------------------------------------------------------------- safety
class SafetyConfig(_Strict):
    """What each side accepts from the other, and the robot side's own limits.

    **Received fields** (:mod:`mmtele.channel.checks`): a command is refused whole unless every
    field is finite, its position lies in the workspace box ``workspace_lo``..``workspace_hi``
    [m], its velocity's norm is at most ``speed_max`` and its width lies in
    ``0``..``width_max``; a parameter packet unless ``0 < K <= stiffness_max``,
    ``0 <= B <= damping_max``, ``0 < n <= 5``, ``0 < w0 <= width_max`` and every mass lies in
    ``0``..``mass_max``. A packet stamped more than ``clock_tolerance`` (plus the handshake's
    own uncertainty) ahead of the receiver's clock is refused as from the future.

    **The robot side** follows the newest command through a rate limiter (``speed_max``,
    ``acceleration_max``); without commands for the link timeout it brakes at
    ``stop_deceleration`` to a stop and holds there. Past ``finger_force_max`` (the gripper's
    grasp force) or ``wrist_force_max`` (the wrist sensor's norm) it stops in the same way, opens
    to the width of its last safe force, and stays there (a reflex, latched for the run). While
    the operator side's force is faded, the grip closes no further than it held when the link
    was healthy (``grip_on_fade``, :mod:`mmtele.robot.safety`)."""

    workspace_lo: tuple[Length, Length, Length] = (0.15, -0.5, 0.0)
    workspace_hi: tuple[Length, Length, Length] = (0.85, 0.5, 0.9)
    speed_max: Velocity = Field(0.5, gt=0.0, le=2.0, description="[m/s]")
    acceleration_max: Acceleration = Field(10.0, gt=0.0, le=100.0, description="[m/s^2]")
    stop_deceleration: Acceleration = Field(3.0, gt=0.0, le=100.0, description="[m/s^2]")
    limiter_bandwidth: Frequency = Field(3.0, gt=0.0, le=500.0, description="how fast the "
                                         "reference takes up a command it cannot pass as it is")
    width_max: Length = Field(0.08, gt=0.0, le=0.5, description="the gripper's opening [m]")
    finger_force_max: Force = Field(60.0, gt=0.0, le=1e4, description="reflex [N]")
    wrist_force_max: Force = Field(60.0, gt=0.0, le=1e4, description="reflex [N]")
    mass_max: Mass = Field(5.0, gt=0.0, le=100.0)
    stiffness_max: float = Field(1e8, gt=0.0, le=1e12, description="[N/m^n]")
    damping_max: float = Field(1e8, gt=0.0, le=1e12, description="[N s/m^(n+1)]")
    clock_tolerance: Time = Field(0.02, ge=0.0, le=10.0)
    grip_on_fade: Literal["hold", "follow"] = Field(
        "hold", description="hold: while the operator side's force is faded (the command's "
        "gain below 1) or the operator is lost, the grip closes no further than the width it "
        "held when the link was last healthy, less grip_margin; follow: as commanded (a "
        "scripted operator, which does not react to the force)")
    grip_margin: Length = Field(0.001, ge=0.0, le=0.05, description="[m] how far below the "
                                "healthy width a grip may close while the force is faded")

    @model_validator(mode="after")
    def _box(self) -> SafetyConfig:
        if not all(lo < hi for lo, hi in zip(self.workspace_lo, self.workspace_hi,
                                             strict=True)):
            raise ValueError(f"safety.workspace_lo {list(self.workspace_lo)} must lie below "
                             f"workspace_hi {list(self.workspace_hi)} on every axis")
        return self



class AnalysisConfig(_Strict):
    """Windows [start, end] in seconds for the per-band metrics, and the convergence band.
    With no windows, the metrics cover the whole run as one window named ``all``."""

    inertial_windows: dict[str, tuple[Time, Time]] = {}
    flexible_windows: dict[str, tuple[Time, Time]] = {}
    # the figures' magnified views, by window name; a window without one is shown as the 20 s
    # around its middle (or whole, if shorter)
    inertial_views: dict[str, tuple[Time, Time]] = {}
    flexible_views: dict[str, tuple[Time, Time]] = {}
    convergence_band: float = Field(0.05, gt=0.0, lt=1.0)


# --------------------------------------------------------------------------- scenario
class Ros2Config(_Strict):
    """ROS 2 topics through Cyclone DDS (the ros2 extra, ``mmtele.ros2``): ROS 2 domain
    ``domain_id``, on loopback only unless ``interface`` (an address or an interface name) is
    given. ``publish: true`` has each live side publish its record on the bag's topics at
    ``rate``."""

    domain_id: int = Field(0, ge=0, le=232)
    interface: str | None = Field(None, min_length=1, max_length=64,
                                  pattern=r"^[A-Za-z0-9_.:-]+$")
    publish: bool = False
    rate: Frequency = Field(50.0, gt=0.0, le=1000.0)


class Scenario(_Strict):
    """One run: every block's parameters, the script, and the seed."""

    # a file name of its own: no separators, and not "." or ".." (the run folder is runs/<name>)
    name: str = Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
    description: str = ""
    seed: int = Field(0, ge=0)
    duration: Time = Field(150.0, gt=0.0, le=86400.0)
    dt: Time = Field(0.001, ge=1e-5, le=0.01)
    object: ObjectConfig = ObjectConfig()
    robot: RobotConfig = RobotConfig()
    sensors: SensorsConfig = SensorsConfig()
    signals: SignalsConfig = SignalsConfig()
    estimation: EstimationConfig = EstimationConfig()
    channel: ChannelConfig = ChannelConfig()
    operator: OperatorScriptConfig = OperatorScriptConfig()
    operator_side: OperatorSideConfig = OperatorSideConfig()
    safety: SafetyConfig = SafetyConfig()
    analysis: AnalysisConfig = AnalysisConfig()
    ros2: Ros2Config = Ros2Config()

    def windows(self, kind: Literal["inertial", "flexible"]) -> dict[str, tuple[float, float]]:
        """The analysis windows of a sub-model; the whole run if the scenario names none."""
        named = (self.analysis.inertial_windows if kind == "inertial"
                 else self.analysis.flexible_windows)
        return dict(named) if named else {"all": (0.0, self.duration)}

    def views(self, kind: Literal["inertial", "flexible"]) -> dict[str, tuple[float, float]]:
        """The figures' magnified view [s] of each analysis window of a sub-model: the one the
        scenario names, else the window itself up to 20 s long, the middle 20 s of a longer one,
        and for a run without windows (one window, the whole run, which its overview shows) the
        middle quarter of the run, at most 20 s."""
        named = (self.analysis.inertial_views if kind == "inertial"
                 else self.analysis.flexible_views)
        out = {}
        whole = not (self.analysis.inertial_windows if kind == "inertial"
                     else self.analysis.flexible_windows)
        for w, (a, b) in self.windows(kind).items():
            if w in named:
                out[w] = named[w]
            elif whole:  # the whole run: its overview shows it; magnify its middle quarter
                mid, half = 0.5 * (a + b), min(10.0, 0.125 * (b - a))
                out[w] = (mid - half, mid + half)
            elif b - a <= 20.0:
                out[w] = (a, b)
            else:
                mid = 0.5 * (a + b)
                out[w] = (mid - 10.0, mid + 10.0)
        return out

    @property
    def link_timeout(self) -> float:
        """Age [s] of the newest parameters beyond which the operator side fades out."""
        if self.operator_side.link_timeout is not None:
            return self.operator_side.link_timeout
        b = self.channel.backward
        mmt = self.operator_side.architecture == "mmt"
        gap = 1.0 / self.estimation.packet_rate if mmt else self.dt
        if self.channel.deadband is not None and mmt:
            gap = max(gap, self.channel.keepalive)
        return b.delay + b.vary + 3.0 * b.jitter + gap + 0.1

    def beside(self) -> Scenario | None:
        """This scenario with the estimators beside (``estimation.beside``) in the place of the
        first set; None if it has none."""
        b = self.estimation.beside
        if b is None:
            return None
        est = self.estimation.model_copy(update={"flexible": b.flexible,
                                                 "inertial": b.inertial, "beside": None})
        return self.model_copy(update={"estimation": est})

    @property
    def n_ticks(self) -> int:
        return int(round(self.duration / self.dt))

    def ticks(self, seconds: float) -> int:
        """A duration in whole ticks."""
        return int(round(seconds / self.dt))

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        self._check_rates()
        self._check_sources()
        self._check_geometry()
        self._check_timeline()
        self._check_stable()
        return self

    def _check_rates(self) -> None:
        """Every sensor's and the packets' rate divides the base rate; the cutoff is below
        Nyquist."""
        rate = 1.0 / self.dt
        for key in ("finger_force", "grip_width", "ee_pose", "ee_twist", "wrist_wrench"):
            s = getattr(self.sensors, key)
            ratio = rate / s.rate
            if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
                raise ValueError(
                    f"sensors.{key}.rate: {s.rate} Hz must divide the base rate {rate:g} Hz")
        ratio = rate / self.estimation.packet_rate
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(f"estimation.packet_rate: {self.estimation.packet_rate} Hz must "
                             f"divide the base rate {rate:g} Hz")
        if not self.signals.cutoff < 0.5 * rate:
            raise ValueError(f"signals.cutoff: {self.signals.cutoff} Hz must be below Nyquist "
                             f"({0.5 * rate:g} Hz)")

    def _check_sources(self) -> None:
        """The finger force comes from where the robot backend can give it."""
        if self.sensors.finger_force.source == "ros2" and self.robot.backend == "sim":
            raise ValueError("sensors.finger_force.source: ros2 needs a robot backend that runs "
                             "outside compiled code (robot.backend: mujoco or franka)")
        if self.robot.backend == "franka" and self.sensors.finger_force.source != "ros2":
            raise ValueError("robot.backend: franka needs sensors.finger_force.source: ros2 "
                             "(a Franka Hand measures no finger force; a fingertip sensor's "
                             "topic gives it)")

    def _check_geometry(self) -> None:
        """The robot starts inside its workspace, and the grip holds the object without
        opening past it or closing past zero."""
        sf = self.safety
        p0 = self.robot.start_position
        if not all(lo <= p <= hi for lo, p, hi in zip(sf.workspace_lo, p0, sf.workspace_hi,
                                                      strict=True)):
            raise ValueError(f"robot.start_position {list(p0)} lies outside the workspace "
                             f"safety.workspace_lo {list(sf.workspace_lo)} .. workspace_hi "
                             f"{list(sf.workspace_hi)}")
        w0 = self.object.width
        hold = self.operator.hold_width
        if not hold < w0:
            raise ValueError(f"operator.hold_width: {hold} m must be below object.width {w0} m "
                             f"so the fingers hold the object")
        for i, g in enumerate(self.operator.grip):
            if hold + g.amplitude >= w0:
                raise ValueError(
                    f"operator.grip[{i}].amplitude: {g.amplitude} m opens the gripper past the "
                    f"object (hold_width + amplitude must be < object.width = {w0} m)")
            if hold - g.amplitude <= 0.0:
                raise ValueError(f"operator.grip[{i}].amplitude: {g.amplitude} m closes the "
                                 f"gripper past zero width")

    def _check_timeline(self) -> None:
        """The operator's script, the analysis windows and views, and the object's changes
        lie inside the run."""
        spans = [("motion", i, m.start, m.duration) for i, m in enumerate(self.operator.motion)]
        spans += [("grip", i, g.start, g.duration) for i, g in enumerate(self.operator.grip)]
        for label, i, start, duration in spans:
            if start + duration > self.duration + 1e-9:
                raise ValueError(f"operator.{label}[{i}]: ends at {start + duration} s, after "
                                 f"the run ({self.duration} s)")
        for label, windows in (("inertial_windows", self.analysis.inertial_windows),
                               ("flexible_windows", self.analysis.flexible_windows)):
            for wname, (a, b) in windows.items():
                if not 0.0 <= a < b <= self.duration + 1e-9:
                    raise ValueError(f"analysis.{label}.{wname}: [{a}, {b}] s must satisfy "
                                     f"0 <= start < end <= duration ({self.duration} s)")
        for kind in ("inertial", "flexible"):
            label = f"{kind}_views"
            for wname, (a, b) in getattr(self.analysis, label).items():
                if wname not in self.windows(kind):
                    raise ValueError(f"analysis.{label}.{wname}: no analysis window of that "
                                     f"name (known: {', '.join(self.windows(kind))})")
                if not 0.0 <= a < b <= self.duration + 1e-9:
                    raise ValueError(f"analysis.{label}.{wname}: [{a}, {b}] s must satisfy "
                                     f"0 <= start < end <= duration ({self.duration} s)")
        for i, ch in enumerate(self.object.changes):
            if ch.at >= self.duration:
                raise ValueError(f"object.changes[{i}].at: {ch.at} s is not inside the run "
                                 f"({self.duration} s)")

    def _check_stable(self) -> None:
        """The stiffest mode keeps the integrator stable."""
        omega = self.stiffest_mode()
        if omega * self.dt >= 1.0:
            raise ValueError(
                f"object.contact: the stiffest mode, {omega:.0f} rad/s, breaks the integrator's "
                f"stability margin at dt = {self.dt} s (need omega dt < 1, the bound is 2); "
                f"lower K or dt")

    def stiffest_mode(self) -> float:
        """Highest natural frequency [rad/s] of the plant at the held grip (linearised;
        :func:`mmtele.scenario.physics.stiffest_mode`)."""
        from mmtele.scenario.physics import stiffest_mode

        return stiffest_mode(self)
