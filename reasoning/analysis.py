"""What ``gozone check`` says of a valid mission's graph: the zones and cycles the start can
never reach, the dead ends with no way out, and whether the start can be reached again.

These are warnings, not errors: a mission may hold a spare cycle or end at a dock on purpose
(``gozone check --strict`` makes them an exit code 1). Everything is linear in the number of
steps.

Examples
--------
>>> from reasoning.loader import parse_mission
>>> m = parse_mission('''
... gozone: 1
... name: demo
... zones: {a: [0, 0], b: [10, 0], c: [10, 10], dock: [0, 20], x: [50, 0], y: [60, 0]}
... cycles:
...   sq:
...     - {from: a, to: b, heading: auto, until: {elapsed: 10}}
...     - {from: b, to: c, heading: auto, until: {elapsed: 10}}
...     - {from: c, to: a, heading: auto, until: {elapsed: 10}}
...   far:
...     - {from: x, to: y, heading: auto, until: {elapsed: 10}}
...     - {from: y, to: x, heading: auto, until: {elapsed: 10}}
... transitions:
...   - {from: c, to: dock, heading: auto, until: {elapsed: 30}}
... ''', "demo.yaml")
>>> r = analyse(m)
>>> r.unreachable_cycles, r.dead_ends, r.start_returns
(['far'], ['dock'], True)
>>> for w in r.warnings(m): print(w)
line 10: cycle far cannot be reached from the start a
line 4: zone dock is a dead end: no leg or transition leaves it
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from .mission import Mission

__all__ = ["Reachability", "analyse"]

_LISTED = 10  # names listed in one warning before "and N more"


@dataclass(frozen=True)
class Reachability:
    """The mission graph seen from the start.

    ``unreachable_zones`` are zones outside every cycle that no route from the start enters
    (zones in no step at all are left to the loader's own warning); ``unreachable_cycles``
    the cycles no route enters; ``dead_ends`` the reachable zones no step leaves;
    ``start_returns`` whether some route leads from the start back to it.
    """

    unreachable_zones: list
    unreachable_cycles: list
    dead_ends: list
    start_returns: bool

    def warnings(self, mission: Mission) -> list[str]:
        """The findings as ``line N: ...`` warnings, in the style of the loader's."""
        out = []
        for cid in self.unreachable_cycles[:_LISTED]:
            out.append(f"line {mission.cycles[cid].line}: cycle {cid} cannot be reached from "
                       f"the start {mission.start}")
        if len(self.unreachable_cycles) > _LISTED:
            out.append(f"and {len(self.unreachable_cycles) - _LISTED} more cycles cannot be "
                       f"reached from the start {mission.start}")
        for zid in self.unreachable_zones[:_LISTED]:
            out.append(f"line {mission.zones[zid].line}: zone {zid} cannot be reached from "
                       f"the start {mission.start}")
        if len(self.unreachable_zones) > _LISTED:
            out.append(f"and {len(self.unreachable_zones) - _LISTED} more zones cannot be "
                       f"reached from the start {mission.start}")
        for zid in self.dead_ends[:_LISTED]:
            out.append(f"line {mission.zones[zid].line}: zone {zid} is a dead end: no leg or "
                       "transition leaves it")
        if len(self.dead_ends) > _LISTED:
            out.append(f"and {len(self.dead_ends) - _LISTED} more dead ends")
        if not self.start_returns:
            out.append(f"line {mission.zones[mission.start].line}: the start "
                       f"{mission.start} cannot be reached again once left")
        return out


def analyse(mission: Mission) -> Reachability:
    """Reachability from the mission's start (breadth-first over legs and transitions)."""
    out: dict[str, list[str]] = {}
    used = set()
    for s in mission.steps:
        out.setdefault(s.source, []).append(s.target)
        used.add(s.source)
        used.add(s.target)
    start = mission.start
    seen = {start}
    todo = deque([start])
    returns = False
    while todo:
        z = todo.popleft()
        for t in out.get(z, ()):
            if t == start:
                returns = True
            if t not in seen:
                seen.add(t)
                todo.append(t)
    cycles = [cid for cid, c in mission.cycles.items() if not any(z in seen for z in c.zones)]
    zones = [zid for zid, z in mission.zones.items()
             if z.cycle is None and zid not in seen and zid in used]
    dead = [zid for zid in mission.zones if zid in seen and zid not in out]
    return Reachability(zones, cycles, dead, returns)
