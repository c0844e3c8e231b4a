"""Streaming signal processing: low-pass filters and differentiators run one sample at a time."""

from mmtele.signals.differentiate import diff_bank_step
from mmtele.signals.filters import design_lowpass, sos_bank_init, sos_bank_step

__all__ = [
    "design_lowpass",
    "diff_bank_step",
    "sos_bank_init",
    "sos_bank_step",
]
