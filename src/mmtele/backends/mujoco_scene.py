"""The MuJoCo scene: a Franka Panda arm with the Franka hand, a soft block between its fingers,
and the support it is grasped from.

**Where the Panda comes from.** The arm's and the hand's meshes and masses are the Franka model
that ships in the ``gymnasium-robotics`` wheel (``envs/assets/kitchen_franka/franka_assets``:
Vikash Kumar's Panda model, Apache-2.0, in an MIT-licensed wheel), which loads offline; the
``mujoco-menagerie`` package downloads its models at run time and so fails without a network.
The kinematic chain is restated here, link by link with that model's frames, joint ranges and
masses, with two changes a force-sensing rig needs:

- the hand is a body of its own, welded to link 7 at the **flange**, where a ``force`` and a
  ``torque`` sensor measure what the hand (with its fingers and what they hold) does to the arm,
  as a flange force/torque sensor does;
- each finger carries a flat **pad** (a box) in place of the model's stack of capsules, so that
  the finger's contact with the object has one normal, along the closing axis.

The hand points down, its fingers close along the world's y axis, and finger 1 (the one the
finger-force sensor is on) sits on the +y side, as mmtele's convention has it
(:mod:`mmtele.bag.conventions`).

**The object** is a ``flexcomp`` grid (MuJoCo's deformable body): a block ``width`` along the
closing axis, with the mass, Young's modulus, Poisson ratio and damping the scenario gives. Since
MuJoCo 4.0, flex elasticity is not integrated under the implicit integrators (loading fails with
"flex elasticity is no longer integrated implicitly ..."), so the scene uses
``integrator="discrete"``, which MuJoCo names for it; ``Euler`` at 1 ms left the block floating
in the same test. The grid's resolution sets the cost: 2x2x2 vertices (the default) runs at about
real time with the arm on a 2-core machine, 3x3x3 at a third of it (``docs/mujoco.md``).

Units: metres, kilograms, seconds, newtons, radians.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path

from mmtele.errors import MissingExtraError

HOME = (0.45, 0.0, 0.35)
"""Where the end effector (between the finger pads' centres) starts in the world [m], by default:
the scenario's ``robot.start_position``, which the native simulator starts from too."""
ARM_START = (0.0, 0.3, 0.0, -2.2, 0.0, 0.9, 0.0)
"""The joint configuration [rad] the search for the home pose starts from
(:func:`mmtele.backends.mujoco_robot.home_configuration`)."""
PAD_HALF = (0.009, 0.004, 0.012)
"""Half sizes of a finger pad [m]: 18 mm wide, 8 mm thick, 24 mm tall."""
FLANGE_Z = 0.107
"""The flange's offset along link 7's axis [m], where the hand is mounted."""
EE_Z = 0.1654 + 0.058
"""The end effector's offset from link 7 [m]: the pads' centres, 0.058 m past the finger bodies'
origin."""


def franka_assets() -> Path:
    """The folder of the Franka model's meshes in the installed ``gymnasium-robotics`` wheel,
    found without importing the package (whose import loads gymnasium)."""
    spec = importlib.util.find_spec("gymnasium_robotics")
    if spec is None or not spec.submodule_search_locations:
        raise MissingExtraError("the MuJoCo backend needs the mujoco extra: pip install "
                                "'mmtele[mujoco]' (mujoco, gymnasium-robotics)")
    path = Path(list(spec.submodule_search_locations)[0]) / "envs" / "assets" / \
        "kitchen_franka" / "franka_assets" / "meshes"
    if not (path / "visual" / "hand.stl").is_file():
        raise MissingExtraError(f"the Franka meshes are not where gymnasium-robotics keeps them "
                                f"({path}); reinstall it: pip install 'mmtele[mujoco]'")
    return path


@dataclass(frozen=True)
class ObjectSpec:
    """The soft block: ``width`` [m] along the closing axis, ``depth`` and ``height`` [m],
    ``mass`` [kg], Young's modulus ``young`` [Pa], ``poisson`` [-], ``damping`` [s] (MuJoCo's
    flex damping, a time constant), ``count`` vertices per edge, ``friction`` [-]."""

    width: float = 0.060
    depth: float = 0.040
    height: float = 0.040
    mass: float = 0.305
    young: float = 1.0e5
    poisson: float = 0.45
    damping: float = 0.002
    count: int = 2
    friction: float = 1.2


_LINKS = (  # name, pos, orientation attribute, joint range, damping, mass (the model's own)
    ("link1", "0 0 0.333", "", (-2.8973, 2.8973), 1.0, 2.7063),
    ("link2", "0 0 0", 'quat="0.707107 -0.707107 0 0"', (-1.7628, 1.7628), 1.0, 2.73046),
    ("link3", "0 -0.316 0", 'quat="0.707107 0.707107 0 0"', (-2.8973, 2.8973), 1.0, 2.04104),
    ("link4", "0.0825 0 0", 'quat="0.707107 0.707107 0 0"', (-3.0718, -0.4), 1.0, 2.08129),
    ("link5", "-0.0825 0.384 0", 'quat="0.707107 -0.707107 0 0"', (-2.8973, 2.8973), 0.5,
     3.00049),
    ("link6", "0 0 0", 'euler="1.57 0 1.57"', (-1.6573, 2.1127), 0.5, 1.3235),
    ("link7", "0.088 0 0", 'euler="1.57 0 0.7854"', (-2.8973, 2.8973), 0.5, 0.2),
)


def _hand_xml(obj: ObjectSpec) -> str:
    """The Franka Hand's MJCF: its flange and end-effector sites, and two fingers on slides,
    each with a pad of the object's friction."""
    px, py, pz = PAD_HALF
    pad = (f'<geom name="{{}}" type="box" size="{px} {py} {pz}" pos="0 {{}} 0.058" '
           f'friction="{obj.friction} 0.02 0.0001" rgba="0.25 0.25 0.25 1"/>')
    hand = f"""<body name="hand" pos="0 0 {FLANGE_Z}" quat="0.92388 0 0 -0.382683">
  <site name="flange" size="0.005"/>
  <geom class="viz" mesh="hand_viz" mass="0.73"/>
  <site name="ee" pos="0 0 {EE_Z - FLANGE_Z}" size="0.004"/>
  <body name="finger_2" pos="0 0 {0.1654 - FLANGE_Z}">
    <joint name="finger_2_joint" type="slide" axis="0 1 0" range="0 0.04" damping="20"
           armature="0.1"/>
    <geom class="viz" mesh="finger_viz" mass="0.0927"/>
    {pad.format("pad_2", py)}
  </body>
  <body name="finger_1" pos="0 0 {0.1654 - FLANGE_Z}">
    <joint name="finger_1_joint" type="slide" axis="0 -1 0" range="0 0.04" damping="20"
           armature="0.1"/>
    <geom class="viz" mesh="finger_viz" quat="0 0 0 1" mass="0.0927"/>
    {pad.format("pad_1", -py)}
  </body>
</body>"""
    return hand


def scene_xml(obj: ObjectSpec, dt: float, object_at: tuple[float, float, float] | None = None,
              support: bool = True) -> str:
    """The scene's MJCF. ``object_at``: the block's centre [m, world] (default: between the
    fingers at ``HOME``); ``support``: a table under it."""
    meshes = franka_assets()
    cx, cy, cz = object_at if object_at is not None else HOME
    n = max(2, int(obj.count))
    r = 0.001  # the vertices' radius: the grid's outer faces lie r beyond its outer vertices
    sx, sy, sz = ((obj.depth - 2 * r) / (n - 1), (obj.width - 2 * r) / (n - 1),
                  (obj.height - 2 * r) / (n - 1))
    assets = "\n".join(
        f'    <mesh name="{m}_viz" file="{meshes / "visual" / (m + ".stl")}"/>'
        for m in ("link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7", "hand",
                  "finger"))
    chain = ""
    for name, pos, orient, (lo, hi), damp, mass in _LINKS:
        chain += (f'<body name="{name}" pos="{pos}" {orient}>'
                  f'<joint name="{name}_joint" range="{lo} {hi}" damping="{damp}" armature="0.1"/>'
                  f'<geom class="viz" mesh="{name}_viz" mass="{mass}"/>')
    hand = _hand_xml(obj)
    closing = "</body>" * len(_LINKS)
    table = (f'<geom name="support" type="box" size="0.15 0.15 0.02" '
             f'pos="{cx} {cy} {cz - 0.5 * obj.height - 0.02}" rgba="0.6 0.5 0.4 1"/>'
             if support else "")
    motors = "\n".join(f'    <motor name="{name}_motor" joint="{name}_joint" gear="1" '
                       f'ctrlrange="-{87 if i < 4 else 12} {87 if i < 4 else 12}"/>'
                       for i, (name, *_rest) in enumerate(_LINKS))
    return f"""<mujoco model="mmtele panda">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{dt}" integrator="discrete" gravity="0 0 -9.81" cone="elliptic"
          impratio="1000"/>
  <visual><global offwidth="640" offheight="480"/></visual>
  <default>
    <default class="viz"><geom type="mesh" contype="0" conaffinity="0" rgba="0.95 0.95 0.92 1"/>
    </default>
  </default>
  <asset>
{assets}
  </asset>
  <worldbody>
    <light pos="0.5 -1 1.5" dir="0 0.6 -0.8"/>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.85 0.85 0.85 1"/>
    {table}
    <body name="link0"><geom class="viz" mesh="link0_viz" mass="2.91242"/>
    {chain}
    {hand}
    {closing}
    </body>
    <flexcomp name="object" type="grid" dim="3" count="{n} {n} {n}"
              spacing="{sx} {sy} {sz}" pos="{cx} {cy} {cz}" radius="{r}"
              mass="{obj.mass}" rgba="0.9 0.45 0.2 1">
      <contact condim="3" solref="0.005 1" solimp="0.95 0.99 0.0005" selfcollide="none"
               friction="{obj.friction}"/>
      <edge equality="false"/>
      <elasticity young="{obj.young}" poisson="{obj.poisson}" damping="{obj.damping}"/>
    </flexcomp>
  </worldbody>
  <actuator>
{motors}
    <position name="finger_1_servo" joint="finger_1_joint" kp="40000" dampratio="1"
              forcerange="-70 70" ctrlrange="0 0.04"/>
    <position name="finger_2_servo" joint="finger_2_joint" kp="40000" dampratio="1"
              forcerange="-70 70" ctrlrange="0 0.04"/>
  </actuator>
  <sensor>
    <force name="flange_force" site="flange"/>
    <torque name="flange_torque" site="flange"/>
    <contact name="pad_1_contact" geom1="pad_1" data="found force" reduce="netforce"/>
    <contact name="pad_2_contact" geom1="pad_2" data="found force" reduce="netforce"/>
  </sensor>
</mujoco>
"""


__all__ = ["ARM_START", "HOME", "ObjectSpec", "franka_assets", "scene_xml"]
