"""The operator side: the scripted operator and the local models that render force."""

from mmtele.master.local_models import Render, RenderParams, render_step
from mmtele.master.operator import GripSegment, MotionSegment, OperatorTrajectory, script_operator

__all__ = [
    "GripSegment",
    "MotionSegment",
    "OperatorTrajectory",
    "Render",
    "RenderParams",
    "render_step",
    "script_operator",
]
