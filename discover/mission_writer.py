"""Write discovered cycles and transitions as a format-1 mission (DESIGN sections 2 and 10).

Zones sit at the bounce points (``c1_1`` is where cycle ``c1``'s first leg starts); each leg is
``{from, to, heading, until: {crosses: D, going: deeper|shallower}}``; transitions are the
open-loop legs of :mod:`discover.transitions`; ``bathymetry:`` names the survey the cycles were
found on (relative to the mission file when it can be), and ``stability:`` holds each cycle's
lap factor and capture radius, ``certified: false`` (only ``gozone certify`` proves).

Examples
--------
>>> import numpy as np
>>> from discover.cycles import Cycle
>>> c = Cycle(3.0, (90.0, 210.0, 330.0), np.array([[0, 0], [100, 0], [50, 80]]), (-1, -1, -1),
...           0.25, capture_radius=12.0, id="c1")
>>> text = mission_text([c], [], name="lake", bathymetry="lake.xyz")
>>> print(text.split("zones:")[1].split("transitions:")[0].strip())
c1_1: [0.0, 0.0]
  c1_2: [100.0, 0.0]
  c1_3: [50.0, 80.0]
cycles:
  c1:
    - {from: c1_1, to: c1_2, heading: 90, until: {crosses: 3, going: shallower}}
    - {from: c1_2, to: c1_3, heading: 210, until: {crosses: 3, going: shallower}}
    - {from: c1_3, to: c1_1, heading: 330, until: {crosses: 3, going: shallower}}
"""

from __future__ import annotations

import math
import os
import re
from typing import Optional, Sequence

from .lapmap import GOING

__all__ = ["mission_text", "write_mission", "zone_id"]


def zone_id(cycle_id: str, k: int) -> str:
    """The id of zone ``k`` (0-based) of a cycle."""
    return f"{cycle_id}_{k + 1}"


def _num(v: float) -> str:
    v = float(v)
    if v == int(v) and abs(v) < 1e12:
        return str(int(v))
    return f"{v:.6g}" if abs(v) >= 1e-3 else f"{v:.6e}"


def _pos(v: float) -> str:
    return f"{round(float(v), 2):.1f}" if round(float(v), 2) == round(float(v), 1) else \
        f"{round(float(v), 2):.2f}"


def mission_text(cycles: Sequence, transitions: Sequence, *, name: str,
                 bathymetry: Optional[str] = None, speed: float = 1.0,
                 start: Optional[str] = None, hysteresis: float = 0.1, confirm: int = 3,
                 min_depth: float = 0.5, timeout_factor: float = 3.0,
                 origin: Optional[tuple] = None, comment: Sequence[str] = (),
                 max_duration: Optional[float] = None, sensor_timeout: float = 5.0) -> str:
    """The mission file's text.

    Parameters
    ----------
    cycles : sequence of Cycle
        With their ids.
    transitions : sequence of dict
        ``{"from", "to", "heading", "elapsed"}`` each (see :mod:`discover.transitions`).
    name : str
        The mission's name (letters, digits, ``_``).
    bathymetry : str, optional
        Written as is.
    origin : (lat, lon), optional
        The geographic origin of the metres (a geographic survey's).
    comment : sequence of str
        Header comment lines.
    max_duration : float, optional
        The mission's ``safety.max_duration``, seconds (None: no limit).
    sensor_timeout : float
        The mission's ``safety.sensor_timeout``, seconds.
    """
    name = re.sub(r"[^A-Za-z0-9_]", "_", name) or "discovered"
    if not name[0].isalpha():
        name = "m_" + name
    lines = [f"# {c}" for c in comment]
    lines += ["gozone: 1", f"name: {name}", f"speed: {_num(speed)}"]
    if cycles:
        lines.append(f"start: {start or zone_id(cycles[0].id, 0)}")
    if origin is not None:
        lines.append(f"origin: {{lat: {float(origin[0]):.7f}, lon: {float(origin[1]):.7f}}}")
    lines.append(f"detection: {{hysteresis: {_num(hysteresis)}, confirm: {int(confirm)}}}")
    lines.append(f"timeout_factor: {_num(timeout_factor)}")
    if bathymetry:
        lines.append(f"bathymetry: {_quote(bathymetry)}")
    limit = "null" if max_duration is None else _num(max_duration)
    lines.append(f"safety: {{sensor_timeout: {_num(sensor_timeout)}, min_depth: {_num(min_depth)}, "
                 f"max_duration: {limit}}}")
    lines.append("zones:")
    for c in cycles:
        for k, (e, n) in enumerate(c.bounces):
            lines.append(f"  {zone_id(c.id, k)}: [{_pos(e)}, {_pos(n)}]")
    lines.append("cycles:")
    for c in cycles:
        lines.append(f"  {c.id}:")
        m = len(c.bounces)
        for k in range(m):
            lines.append(f"    - {{from: {zone_id(c.id, k)}, to: {zone_id(c.id, (k + 1) % m)}, "
                         f"heading: {_num(round(c.headings[k] % 360.0, 6))}, until: "
                         f"{{crosses: {_num(c.isobath)}, going: {GOING[c.goings[k]]}}}}}")
    if transitions:
        lines.append("transitions:")
        for t in transitions:
            lines.append(f"  - {{from: {t['from']}, to: {t['to']}, heading: "
                         f"{_num(round(t['heading'] % 360.0, 3))}, until: {{elapsed: "
                         f"{_num(round(t['elapsed'], 1))}}}}}")
    else:
        lines.append("transitions: []")
    lines.append("stability:")
    for c in cycles:
        radius = c.capture_radius if math.isfinite(c.capture_radius) else None
        lines.append(f"  {c.id}: {{lap_factor: {_num(round(c.lap_factor, 6))}, capture_radius: "
                     f"{'null' if radius is None else _num(round(radius, 2))}, "
                     f"certified: false}}")
    return "\n".join(lines) + "\n"


def _quote(text: str) -> str:
    """A YAML scalar for a path: plain when safe, else single-quoted."""
    if re.fullmatch(r"[A-Za-z0-9_./\-][A-Za-z0-9_./\- ]*", text) and not text.endswith(" "):
        return text
    return "'" + text.replace("'", "''") + "'"


def relative_bathymetry(bathymetry_path: str, mission_path: Optional[str]) -> str:
    """The survey's path as the mission file should name it: relative to the mission's
    folder when possible (the loader resolves it against that folder), else absolute."""
    absolute = os.path.abspath(bathymetry_path)
    if mission_path is None:
        return absolute
    base = os.path.dirname(os.path.abspath(mission_path))
    try:
        rel = os.path.relpath(absolute, base)
    except ValueError:  # another drive (Windows)
        return absolute
    # beside the mission or a few folders away: relative, so that both can move together
    return rel if rel.split(os.sep).count("..") <= 2 else absolute


def write_mission(path: str, text: str) -> None:
    """Write the mission text (raises OSError)."""
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
