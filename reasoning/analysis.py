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
        out: list[str] = []
        away = f"cannot be reached from the start {mission.start}"
        _listed(out, self.unreachable_cycles, lambda c: mission.cycles[c].line,
                f"cycle {{}} {away}", f"more cycles {away}")
        _listed(out, self.unreachable_zones, lambda z: mission.zones[z].line,
                f"zone {{}} {away}", f"more zones {away}")
        _listed(out, self.dead_ends, lambda z: mission.zones[z].line,
                "zone {} is a dead end: no leg or transition leaves it", "more dead ends")
        if not self.start_returns:
            out.append(f"line {mission.zones[mission.start].line}: the start "
                       f"{mission.start} cannot be reached again once left")
        return out


def _listed(out: list, names: list, line_of, one: str, more: str) -> None:
    for name in names[:_LISTED]:
        out.append(f"line {line_of(name)}: " + one.format(name))
    if len(names) > _LISTED:
        out.append(f"and {len(names) - _LISTED} {more}")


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
