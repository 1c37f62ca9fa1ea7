"""Faults to inject into a simulated vehicle, for tests and rehearsals (DESIGN section 8).

=====================  ==================================================================
text                   the fault
=====================  ==================================================================
``echosounder@T[+D]``  no echosounder readings (None) from mission time T, for D s or for
                       ever
``compass@T[+D]``      no heading readings (``Observation.heading`` None)
``freeze@T[+D]``       the echosounder repeats its last reading (the last one before T)
``clock@T:S``          the vehicle's clock jumps by S s at T (negative: backwards), and
                       stays jumped
=====================  ==================================================================

Times are seconds of simulated time since the start of the run (the vehicle's true clock,
which a ``clock`` fault does not move: faults are scheduled on the truth). ``T >= 0``, ``D > 0``,
``S != 0``, all finite. :func:`parse_fault` reads the text form, :meth:`Fault.text` writes it
back, so a fault survives a journal and a command line.

>>> parse_fault("echosounder@120+30")
Fault(kind='echosounder', at=120.0, duration=30.0, jump=None)
>>> parse_fault("clock@60:-30").text()
'clock@60:-30'
>>> parse_fault("freeze@10").active(1e9)
True
>>> parse_fault("compass@-1")
Traceback (most recent call last):
...
vehicles.faults.FaultError: fault 'compass@-1': the time T must be >= 0 s
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Optional

__all__ = ["Fault", "FaultError", "parse_fault", "FAULT_KINDS", "SENSOR_FAULTS"]

SENSOR_FAULTS = ("echosounder", "compass", "freeze")
FAULT_KINDS = SENSOR_FAULTS + ("clock",)

_FORMS = "echosounder@T[+D], compass@T[+D], freeze@T[+D] or clock@T:S"
_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_SENSOR_RE = re.compile(rf"^(?P<kind>[a-z]+)@(?P<at>{_NUMBER})(?:\+(?P<d>{_NUMBER}))?$")
_CLOCK_RE = re.compile(rf"^clock@(?P<at>{_NUMBER}):(?P<s>{_NUMBER})$")


class FaultError(ValueError):
    """A fault that cannot be read or makes no sense (``str`` says which and why)."""


def _g(x: float) -> str:
    return repr(float(x)).removesuffix(".0") if float(x).is_integer() else repr(float(x))


@dataclass(frozen=True)
class Fault:
    """One fault: what fails, when, for how long.

    Attributes
    ----------
    kind : str
        ``echosounder``, ``compass``, ``freeze`` or ``clock``.
    at : float
        Simulated time it starts, s (>= 0).
    duration : float or None
        How long a sensor fault lasts, s; None: for ever. Always None for ``clock``.
    jump : float or None
        A ``clock`` fault's jump, s (negative: backwards); None for the others.
    """

    kind: str
    at: float
    duration: Optional[float] = None
    jump: Optional[float] = None

    def __post_init__(self):
        name = f"fault {self.kind}@{self.at}"
        if self.kind not in FAULT_KINDS:
            raise FaultError(f"{name}: unknown kind {self.kind!r} (one of "
                             f"{', '.join(FAULT_KINDS)})")
        if not (isinstance(self.at, (int, float)) and math.isfinite(self.at) and self.at >= 0):
            raise FaultError(f"{name}: the time T must be a finite number >= 0 s")
        object.__setattr__(self, "at", float(self.at))
        if self.kind == "clock":
            if self.duration is not None:
                raise FaultError(f"{name}: a clock jump has no duration (clock@T:S)")
            if not (isinstance(self.jump, (int, float)) and math.isfinite(self.jump)
                    and self.jump != 0):
                raise FaultError(f"{name}: a clock jump S must be a finite number of seconds, "
                                 f"not 0 (clock@T:S)")
            object.__setattr__(self, "jump", float(self.jump))
        else:
            if self.jump is not None:
                raise FaultError(f"{name}: only a clock fault jumps (KIND@T[+D])")
            if self.duration is not None:
                if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
                        and self.duration > 0):
                    raise FaultError(f"{name}: the duration D must be a finite number > 0 s")
                object.__setattr__(self, "duration", float(self.duration))

    @property
    def end(self) -> float:
        """When a sensor fault ends (inf: never; a clock jump: its instant)."""
        if self.kind == "clock":
            return self.at
        return math.inf if self.duration is None else self.at + self.duration

    def active(self, t: float) -> bool:
        """Whether the fault holds at simulated time ``t`` (a clock jump: once it happened)."""
        if self.kind == "clock":
            return t >= self.at
        return self.at <= t < self.end

    def text(self) -> str:
        """The text form, as :func:`parse_fault` reads it."""
        if self.kind == "clock":
            return f"clock@{_g(self.at)}:{'+' if self.jump > 0 else ''}{_g(self.jump)}"
        tail = "" if self.duration is None else f"+{_g(self.duration)}"
        return f"{self.kind}@{_g(self.at)}{tail}"

    def to_dict(self) -> dict:
        """JSON-able: ``kind``, ``at``, ``duration``, ``jump`` and ``text``."""
        return {"kind": self.kind, "at": self.at, "duration": self.duration,
                "jump": self.jump, "text": self.text()}

    def __str__(self) -> str:
        return self.text()


def parse_fault(text: str) -> Fault:
    """A :class:`Fault` from its text form (``KIND@T[+D]`` or ``clock@T:S``).

    Raises
    ------
    FaultError
        Text of another form, an unknown kind, a time that is negative, NaN or infinite, a
        duration <= 0, a clock jump of 0 or without ``:S``. The message quotes the text.
    """
    if not isinstance(text, str):
        raise FaultError(f"a fault is text ({_FORMS}), not {type(text).__name__}")
    s = text.strip()
    head = f"fault {text!r}"
    try:
        if s.startswith("clock@"):
            m = _CLOCK_RE.match(s)
            if m is None:
                raise FaultError(f"{head}: expected clock@T:S (S seconds, negative for "
                                 f"backwards)")
            return Fault("clock", float(m["at"]), jump=float(m["s"]))
        m = _SENSOR_RE.match(s)
        if m is None:
            kind = s.split("@", 1)[0]
            if "@" in s and kind not in FAULT_KINDS:
                raise FaultError(f"{head}: unknown fault {kind!r} (one of "
                                 f"{', '.join(FAULT_KINDS)})")
            raise FaultError(f"{head}: expected {_FORMS}")
        kind = m["kind"]
        if kind not in SENSOR_FAULTS:
            raise FaultError(f"{head}: unknown fault {kind!r} (one of {', '.join(FAULT_KINDS)})")
        at = float(m["at"])
        duration = None if m["d"] is None else float(m["d"])
        if at < 0:
            raise FaultError(f"{head}: the time T must be >= 0 s")
        if duration is not None and not duration > 0:
            raise FaultError(f"{head}: the duration D must be > 0 s")
        return Fault(kind, at, duration)
    except FaultError as exc:
        if str(exc).startswith(head):
            raise
        raise FaultError(f"{head}: {str(exc).split(': ', 1)[-1]}") from None
