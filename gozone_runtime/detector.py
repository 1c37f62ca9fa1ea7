"""Isobath detection on echosounder readings (arming, confirmed crossing, spikes), and the
watches of the faults: a lost sensor, an implausible reading (a spike), water too shallow.

A crossing of the isobath ``depth`` going ``deeper`` is detected like a Schmitt trigger:

- the detector *arms* once ``confirm`` readings in a row are on the near side, shallower than
  ``depth - hysteresis`` (the report's secondary state: after a turn the vehicle is still beyond
  the isobath it bounced on, and must first come back);
- once armed, it *fires* when ``confirm`` readings in a row are beyond ``depth`` (deeper than
  it).

``shallower`` mirrors this; with no direction, the side of the first confirmed reading
outside the band arms it and the opposite side fires it. A reading on the wrong side (or inside
the band, while arming) restarts the count, so an isolated spike never fires; a missing reading
(None) neither counts nor restarts.

>>> d = IsobathDetector(1.5, "deeper", hysteresis=0.1, confirm=2)
>>> [d.feed(x) for x in (1.2, 1.3, 1.6, 1.45, 1.6, None, 1.7)]
[False, False, False, False, False, False, True]
>>> d.armed, d.crossed
(True, True)
"""

from __future__ import annotations

import math
from collections import deque
from typing import Optional

__all__ = ["IsobathDetector", "SensorWatch", "SpikeFilter", "ShallowWatch"]


class IsobathDetector:
    """Arms on the near side, then fires on a confirmed crossing of the isobath."""

    __slots__ = ("depth", "going", "hysteresis", "confirm", "armed", "crossed", "count", "side",
                 "pending")

    def __init__(self, depth: float, going: Optional[str], hysteresis: float, confirm: int):
        self.depth = depth
        self.going = going
        self.hysteresis = hysteresis
        self.confirm = max(1, int(confirm))
        self.reset()

    def reset(self) -> None:
        """Back to unarmed (a new step begins)."""
        self.armed = False
        self.crossed = False
        self.count = 0
        self.pending = 0  # either way: the side being confirmed while arming
        # +1: fire on readings deeper than the isobath; -1: shallower; 0: not known yet
        self.side = {"deeper": 1, "shallower": -1}.get(self.going, 0)

    def feed_arming(self, reading: Optional[float]) -> bool:
        """Count a reading towards arming; True once armed."""
        if self.armed:
            return True
        if reading is None:
            return False
        z, h = self.depth, self.hysteresis
        if self.side == 0:  # either way: the first side confirmed outside the band arms it
            near = 1 if reading > z + h else (-1 if reading < z - h else 0)
            if near == 0:
                self.count = 0
                return False
            if self.count and self.pending != near:
                self.count = 0
            self.pending = near
            self.count += 1
            if self.count >= self.confirm:
                self.side = -near
                self.armed, self.count = True, 0
            return self.armed
        on_near = reading < z - h if self.side > 0 else reading > z + h
        self.count = self.count + 1 if on_near else 0
        if self.count >= self.confirm:
            self.armed, self.count = True, 0
        return self.armed

    def feed_crossing(self, reading: Optional[float]) -> bool:
        """Count a reading towards the crossing (once armed); True once crossed."""
        if self.crossed:
            return True
        if reading is None or not self.armed:
            return False
        beyond = reading > self.depth if self.side > 0 else reading < self.depth
        self.count = self.count + 1 if beyond else 0
        if self.count >= self.confirm:
            self.crossed = True
        return self.crossed

    def feed(self, reading: Optional[float]) -> bool:
        """Arm then cross on one stream of readings; True once crossed."""
        if not self.armed:
            self.feed_arming(reading)
            return False
        return self.feed_crossing(reading)

    def state(self) -> dict:
        return {"armed": self.armed, "crossed": self.crossed, "count": self.count,
                "side": self.side}


class SensorWatch:
    """Time of the last *fresh* reading of one sensor, in mission time.

    A reading is fresh when it is usable (not None) and is a new sample: a new message of the
    transport (``stamp`` None), or a sample whose own timestamp or sequence number ``stamp``
    differs from the one before (a vehicle that hands its latest sample again hands the same
    stamp). Freshness is never judged by value: a steady compass, or a noise-free sounder over
    a flat bottom, repeats its value and is healthy. :meth:`lost` says whether ``timeout``
    seconds have passed since the last fresh reading (or since :meth:`grace`, the mission
    start, a resume, a spell without a valid clock).

    >>> w = SensorWatch(5.0); w.grace(0.0)
    >>> [w.feed(t, x, s) for t, x, s in ((1, 2.0, 7), (2, 2.0, 8), (3, 2.0, 8), (4, None, 9))]
    [True, True, False, False]
    >>> w.lost(6.9), w.lost(7.0)
    (False, True)
    """

    __slots__ = ("timeout", "fresh_at", "value", "stamp", "repeats")

    def __init__(self, timeout: float):
        self.timeout = timeout
        self.fresh_at = 0.0
        self.value = None
        self.stamp = None
        self.repeats = 0

    def grace(self, now: float) -> None:
        """Count from ``now``: the sensor has ``timeout`` seconds to show a fresh reading."""
        self.fresh_at = now

    def feed(self, now: float, reading: Optional[float], stamp=None) -> bool:
        """Note a reading (None: none) and its stamp (None: new by the transport); True when
        it is fresh."""
        if reading is None:
            return False
        if stamp is not None and stamp == self.stamp:
            self.repeats += 1
            return False
        self.value, self.stamp, self.fresh_at, self.repeats = reading, stamp, now, 0
        return True

    def lost(self, now: float) -> bool:
        return now - self.fresh_at >= self.timeout

    def why(self) -> str:
        """Why the sensor counts as lost (for the operator)."""
        if self.repeats:
            return (f"stale: the same sample (stamp {self.stamp}) handed again {self.repeats} "
                    "times")
        return "no reading"

    def state(self) -> dict:
        return {"fresh_at": self.fresh_at, "value": self.value, "stamp": self.stamp,
                "repeats": self.repeats}


class SpikeFilter:
    """Plausibility of each fresh echosounder reading: does it continue the bottom seen so far?

    The filter tracks the water depth: a reading counts when it lies within
    ``base + rate * dt`` metres of the last reading that counted, ``dt`` s before (``rate``
    is the fastest the true depth can change under the vehicle, the bottom's slope bound times
    its speed; ``base`` covers the sounder's noise). True readings continue the track; spikes
    (fish, bubbles, a second echo, a reading clamped at the surface) jump off it by metres
    and are left out, however many of them there are, as long as some true readings come.
    With no track yet (the mission's start), or none for ``relock`` s (the track lost: a wall,
    a long silence), a reading counts when at least ``need`` of the ``window - 1`` readings
    before it agree with it within the same bound: the track starts again from readings that
    agree with each other. At the start those readings were held back, not dropped: when the
    first track starts, the held readings that agree with the one that starts it count too,
    late but in their order (:meth:`take`), so the start of a mission loses no true reading to
    the filter. At a relock they stay out: they left a track once known, and a relock can
    be onto repeated spikes, which they would then count several times over.

    >>> f = SpikeFilter(base=0.15, rate=0.25, need=2, window=9)
    >>> [f.feed(0.2 * k, x) for k, x in enumerate((6.5, 2.0, 2.01, 2.02, 6.4, 0.9, 2.03, 4.1))]
    [False, False, False, True, False, False, True, False]
    >>> f = SpikeFilter(base=0.15, rate=0.25, need=2, window=9)
    >>> [f.take(0.5 * k, x) for k, x in enumerate((6.5, 2.0, 2.01, 2.02, 6.4, 2.03))]
    [[], [], [], [(0.5, 2.0), (1.0, 2.01), (1.5, 2.02)], [], [(2.5, 2.03)]]
    """

    __slots__ = ("base", "rate", "need", "relock", "_window", "_track", "_track_t", "_all")

    def __init__(self, base: float = 0.15, rate: float = 0.25, need: int = 3, window: int = 9,
                 relock: float = 2.0):
        self.base = float(base)
        self.rate = float(rate)
        self.need = max(0, int(need))
        self.relock = float(relock)
        # [time, reading, counted]: the readings before the next one, counted or held back
        self._window: deque = deque(maxlen=max(1, int(window) - 1))
        self._track: Optional[float] = None
        self._track_t = 0.0
        self._all = self.rate == math.inf

    def feed(self, now: float, reading: float) -> bool:
        """Take a fresh reading at mission time ``now``; True when it counts (always, with an
        infinite ``rate``). The held readings it may release are :meth:`take`'s."""
        return bool(self.take(now, reading))

    def take(self, now: float, reading: float) -> list:
        """Take a fresh reading at mission time ``now``; the ``(time, reading)`` pairs that
        count from now on, in their order: none (a spike, or a reading held back while no
        track is known), this one (on the track), or, when this reading starts the track,
        the readings held since the start that agree with it, then this one (only the first
        track releases readings)."""
        if self._all:
            return [(now, reading)]
        track, since = self._track, now - self._track_t
        held: list = []
        if track is not None and since <= self.relock:
            tol = self.base + self.rate * (since if since > 0.0 else 0.0)
            ok = -tol <= reading - track <= tol
        else:
            base, rate = self.base, self.rate
            agree = [entry for entry in self._window
                     if abs(reading - entry[1]) <= base + rate * (now - entry[0])]
            ok = len(agree) >= self.need
            if ok and track is None:  # the first track: the readings held since the start
                held = [entry for entry in agree if not entry[2]]
                for entry in held:
                    entry[2] = True
        self._window.append([now, reading, ok])
        if not ok:
            return []
        self._track, self._track_t = reading, now
        return [(t, d) for t, d, _ in held] + [(now, reading)]


class ShallowWatch:
    """Water shallower than ``depth`` under the vehicle, confirmed by ``confirm`` readings in a
    row (like an isobath crossing: a single spike does not count; a missing reading neither
    counts nor restarts).

    >>> w = ShallowWatch(0.5, 2)
    >>> [w.feed(x) for x in (0.4, 0.9, 0.4, None, 0.3)]
    [False, False, False, False, True]
    """

    __slots__ = ("depth", "confirm", "count")

    def __init__(self, depth: float, confirm: int):
        self.depth = depth
        self.confirm = max(1, int(confirm))
        self.count = 0

    def feed(self, reading: Optional[float]) -> bool:
        if reading is not None:
            self.count = self.count + 1 if reading < self.depth else 0
        return self.count >= self.confirm
