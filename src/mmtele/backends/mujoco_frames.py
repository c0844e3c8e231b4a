"""Pictures of a MuJoCo run: the robot and the block rendered offscreen at the protocol's phases,
as one strip of stills for the report (``mujoco_frames.png``).

MuJoCo's :class:`mujoco.Renderer` needs an OpenGL context without a display: EGL (Mesa's
``libEGL_mesa``) where present, else OSMesa (Debian's ``libosmesa6``), chosen by ``MUJOCO_GL``
before mujoco is imported (:func:`choose_gl`). Where neither works the run goes on without
pictures and says why (:class:`FrameStrip` keeps the reason); a picture is never worth a failed
run.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

FRAMES = "mujoco_frames.png"
SIZE = (320, 240)
"""Width and height [px] of one still."""


def choose_gl() -> None:
    """Set ``MUJOCO_GL`` (if the user has not) to a headless backend this machine has."""
    if "MUJOCO_GL" in os.environ:
        return
    import ctypes.util

    if ctypes.util.find_library("EGL"):
        os.environ["MUJOCO_GL"] = "egl"
    elif ctypes.util.find_library("OSMesa"):
        os.environ["MUJOCO_GL"] = "osmesa"


def phase_ticks(sc: Any) -> list[tuple[int, str]]:
    """The ticks to picture, with a label each: the start, the middle of each motion and grip
    segment, and the last tick."""
    out = [(0, "start, held")]
    for kind, segs in (("motion", sc.operator.motion), ("grip", sc.operator.grip)):
        for s in segs:
            mid = min(s.start + 0.5 * s.duration, sc.duration)
            what = f"{s.frequency:g} Hz" if s.frequency is not None else "held squeeze"
            out.append((sc.ticks(mid), f"{kind} {what}, t = {mid:g} s"))
    out.append((sc.n_ticks - 1, f"end, t = {sc.duration:g} s"))
    unique: dict[int, str] = {}
    for k, label in sorted(out):
        unique.setdefault(k, label)
    return list(unique.items())[:6]


class FrameStrip:
    """Stills of a MuJoCo model, taken when asked, written as one strip."""

    def __init__(self, model: Any, ticks: list[tuple[int, str]]) -> None:
        self.ticks = dict(ticks)
        self.frames: list[tuple[str, NDArray[np.uint8]]] = []
        self.reason = ""
        self.renderer: Any = None
        try:
            import mujoco

            self.renderer = mujoco.Renderer(model, SIZE[1], SIZE[0])
            self.camera = mujoco.MjvCamera()
            self.camera.lookat[:] = (0.45, 0.0, 0.33)
            self.camera.distance, self.camera.azimuth, self.camera.elevation = 0.55, 135.0, -20.0
        except Exception as exc:  # noqa: BLE001 - no GL context here: no pictures, say why
            self.reason = f"no offscreen OpenGL ({type(exc).__name__}: {exc})"

    def maybe(self, k: int, data: Any) -> None:
        """Take tick ``k``'s still if it is one of the phases."""
        if self.renderer is None or k not in self.ticks:
            return
        self.renderer.update_scene(data, camera=self.camera)
        self.frames.append((self.ticks[k], self.renderer.render().copy()))

    def write(self, folder: Path) -> str | None:
        """The strip into ``folder``; its file name, or None (with :attr:`reason`) if none."""
        if not self.frames:
            self.reason = self.reason or "no still was taken"
            return None
        from PIL import Image, ImageDraw

        w, h = SIZE
        strip = Image.new("RGB", (w * len(self.frames), h + 18), "white")
        draw = ImageDraw.Draw(strip)
        for i, (label, img) in enumerate(self.frames):
            strip.paste(Image.fromarray(img), (i * w, 18))
            draw.text((i * w + 4, 3), label, fill=(40, 40, 40))
        strip.save(folder / FRAMES)
        return FRAMES


__all__ = ["FRAMES", "FrameStrip", "choose_gl", "phase_ticks"]
