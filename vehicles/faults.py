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
``clock@T:stop``       the vehicle's clock stops advancing at T, for ever
``echosounder-bias     the echosounder reads B m deeper than the truth from T (negative:
@T:B``                 shallower), for ever
``compass-bias@T:D``   the compass reads D degrees more than the truth from T, for ever (the
                       vehicle, steering on it, heads D degrees less than commanded)
=====================  ==================================================================

Times are seconds of simulated time since the start of the run (the vehicle's true clock,
which a ``clock`` fault does not move: faults are scheduled on the truth). ``T >= 0``, ``D > 0``,
``S != 0``, ``B`` and ``D`` of a bias non-zero, all finite. :func:`parse_fault` reads the text form, :meth:`Fault.text` writes it
back, so a fault survives a journal and a command line.

>>> parse_fault("echosounder@120+30")
Fault(kind='echosounder', at=120.0, duration=30.0, jump=None, bias=None)
>>> parse_fault("clock@60:-30").text(), parse_fault("clock@60:stop").stop
('clock@60:-30', True)
>>> parse_fault("echosounder-bias@20:+0.6").bias
0.6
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

__all__ = ["Fault", "FaultError", "parse_fault", "FAULT_KINDS", "SENSOR_FAULTS", "BIAS_FAULTS"]

SENSOR_FAULTS = ("echosounder", "compass", "freeze")
BIAS_FAULTS = ("echosounder-bias", "compass-bias")
FAULT_KINDS = SENSOR_FAULTS + ("clock",) + BIAS_FAULTS

_FORMS = ("echosounder@T[+D], compass@T[+D], freeze@T[+D], clock@T:S, clock@T:stop, "
          "echosounder-bias@T:B or compass-bias@T:D")
_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_SENSOR_RE = re.compile(rf"^(?P<kind>[a-z]+)@(?P<at>{_NUMBER})(?:\+(?P<d>{_NUMBER}))?$")
_CLOCK_RE = re.compile(rf"^clock@(?P<at>{_NUMBER}):(?:(?P<s>{_NUMBER})|(?P<stop>stop))$")
_BIAS_RE = re.compile(rf"^(?P<kind>[a-z]+-bias)@(?P<at>{_NUMBER}):(?P<b>{_NUMBER})$")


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
        ``echosounder``, ``compass``, ``freeze``, ``clock``, ``echosounder-bias`` or
        ``compass-bias``.
    at : float
        Simulated time it starts, s (>= 0).
    duration : float or None
        How long a sensor fault lasts, s; None: for ever. Always None for ``clock`` and the
        biases.
    jump : float or None
        A ``clock`` fault's jump, s (negative: backwards); None for the others, and for a
        clock that stops.
    bias : float or None
        A bias fault's offset: metres deeper (``echosounder-bias``), degrees more
        (``compass-bias``); None for the others.
    """

    kind: str
    at: float
    duration: Optional[float] = None
    jump: Optional[float] = None
    bias: Optional[float] = None

    @property
    def stop(self) -> bool:
        """A clock that stops (``clock@T:stop``)."""
        return self.kind == "clock" and self.jump is None

    def __post_init__(self):
        name = f"fault {self.kind}@{self.at}"
        if self.kind not in FAULT_KINDS:
            raise FaultError(f"{name}: unknown kind {self.kind!r} (one of "
                             f"{', '.join(FAULT_KINDS)})")
        if not (isinstance(self.at, (int, float)) and math.isfinite(self.at) and self.at >= 0):
            raise FaultError(f"{name}: the time T must be a finite number >= 0 s")
        object.__setattr__(self, "at", float(self.at))
        if self.kind in BIAS_FAULTS:
            if self.duration is not None or self.jump is not None:
                raise FaultError(f"{name}: a bias has neither duration nor jump "
                                 f"({self.kind}@T:B)")
            if not (isinstance(self.bias, (int, float)) and math.isfinite(self.bias)
                    and self.bias != 0):
                raise FaultError(f"{name}: a bias B must be a finite number, not 0 "
                                 f"({self.kind}@T:B)")
            object.__setattr__(self, "bias", float(self.bias))
        elif self.bias is not None:
            raise FaultError(f"{name}: only a bias fault has a bias")
        elif self.kind == "clock":
            if self.duration is not None:
                raise FaultError(f"{name}: a clock jump has no duration (clock@T:S)")
            if self.jump is not None and not (isinstance(self.jump, (int, float))
                                              and math.isfinite(self.jump) and self.jump != 0):
                raise FaultError(f"{name}: a clock jump S must be a finite number of seconds, "
                                 f"not 0 (clock@T:S), or stop")
            if self.jump is not None:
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
            if self.jump is None:
                return f"clock@{_g(self.at)}:stop"
            return f"clock@{_g(self.at)}:{'+' if self.jump > 0 else ''}{_g(self.jump)}"
        if self.kind in BIAS_FAULTS:
            return f"{self.kind}@{_g(self.at)}:{'+' if self.bias > 0 else ''}{_g(self.bias)}"
        tail = "" if self.duration is None else f"+{_g(self.duration)}"
        return f"{self.kind}@{_g(self.at)}{tail}"

    def to_dict(self) -> dict:
        """JSON-able: ``kind``, ``at``, ``duration``, ``jump``, ``stop``, ``bias`` and
        ``text``."""
        return {"kind": self.kind, "at": self.at, "duration": self.duration,
                "jump": self.jump, "stop": self.stop, "bias": self.bias, "text": self.text()}

    def __str__(self) -> str:
        return self.text()


def parse_fault(text: str) -> Fault:
    """A :class:`Fault` from its text form (``KIND@T[+D]``, ``clock@T:S``, ``clock@T:stop``,
    ``KIND-bias@T:B``).

    Raises
    ------
    FaultError
        Text of another form, an unknown kind, a time that is negative, NaN or infinite, a
        duration <= 0, a clock jump of 0 or without ``:S``, a bias of 0 or without ``:B``.
        The message quotes the text.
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
                                 f"backwards) or clock@T:stop")
            return Fault("clock", float(m["at"]),
                         jump=None if m["stop"] else float(m["s"]))
        kind = s.split("@", 1)[0]
        if kind in BIAS_FAULTS:
            m = _BIAS_RE.match(s)
            if m is None:
                unit = "metres deeper" if kind == "echosounder-bias" else "degrees"
                raise FaultError(f"{head}: expected {kind}@T:B (B {unit}, non-zero)")
            if float(m["at"]) < 0:
                raise FaultError(f"{head}: the time T must be >= 0 s")
            return Fault(kind, float(m["at"]), bias=float(m["b"]))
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
