"""Calling a compiled step from a live loop without numba's per-call type dispatch.

On every call a numba dispatcher works out the numba type of each argument to pick the compiled
version; for the robot side's step, whose arguments are the blocks' state (named tuples of some
fifty arrays), that takes 14 of the call's 28 µs. A live loop calls the same step with the same
objects every tick, so :class:`Bound` resolves the compiled version once, from the first call's
arguments, and then calls its entry point directly (the arguments are still unpacked, their types
no longer looked up). The types are not checked again: a caller must pass objects of the first
call's types every time, as the live sides do (the same arrays and bundles each tick); an object of
another type is not converted and must not be passed.
"""

from __future__ import annotations

from typing import Any


class Bound:
    """``Bound(f)(*args)`` calls the numba dispatcher ``f``; after the first call, through the
    entry point compiled for that call's argument types."""

    def __init__(self, f: Any) -> None:
        self.f = f
        self.entry: Any = None
        self.sig: tuple[Any, ...] | None = None

    def __call__(self, *args: Any) -> Any:
        if self.entry is not None:
            return self.entry(*args)
        out = self.f(*args)
        try:
            sig = tuple(self.f.typeof_pyval(a) for a in args)
            self.entry = self.f.overloads[sig].entry_point
            self.sig = sig
        except (AttributeError, KeyError):  # not a numba dispatcher, or not this version
            self.entry = None
        return out
