"""Export a mission net: TINA ``.net`` text, Graphviz DOT, and SVG through the ``dot`` program.

(PNML is :mod:`petri.pnml`, on the net's :meth:`~petri.mission_net.MissionNet.to_ptnet`.)

TINA's textual format (the ``.net`` files of the TINA toolbox, ``tina -help``), in integer
time, the unit said in the first comment::

    # Go-Zone mission net ty_colo_net: time unit 1 s (interval bounds are integers of that unit)
    net ty_colo_net
    pl s1_a1_b1 (1)
    tr arrive_1 [60,60] s1_a1_b1 -> s2_b1_c1_arming s2_b1_c1_clock
    tr timeout_1 [180,180] s1_a1_b1 -> abort

Names are written as they are when they are plain identifiers, in braces otherwise; an interval
open on the right is ``[a,w[``.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from typing import Optional

from reasoning.errors import GozoneError

from .mission_net import MissionNet

__all__ = ["tina_text", "tina_scale", "ExportError", "dot_text", "render_svg", "render_dot",
           "dot_available"]

_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_']*\Z")


def _tina_name(name: str) -> str:
    if _PLAIN.match(name):
        return name
    return "{" + name.replace("\\", "\\\\").replace("}", "\\}").replace("{", "\\{") + "}"


class ExportError(GozoneError):
    """A net that cannot be written in a format (bad input: exit 2)."""


def tina_scale(net: MissionNet, finest: int = 3) -> tuple[int, bool]:
    """The time unit of the TINA export: ``10**-k`` s for the least ``k <= finest`` that makes
    every finite bound an integer, and whether the bounds had to be rounded outward to
    ``10**-finest`` s (earliest down, latest up) because none does.

    >>> from reasoning.plan import Plan
    >>> from petri.mission_net import build_mission_net
    >>> p = Plan.from_dict({"query": "q", "start": "a", "steps": [{"from": "a", "to": "b",
    ...     "kind": "leg", "cycle": None, "lap": None, "heading": 0, "cost": 1,
    ...     "until": {"elapsed": 131.25}}]})
    >>> tina_scale(build_mission_net(p))
    (2, False)
    """
    bounds = [b for t in net.transitions.values() for b in t.interval if math.isfinite(b)]
    bounds += [t.guard.seconds for t in net.transitions.values()
               if hasattr(t.guard, "seconds")]
    for k in range(finest + 1):
        f = 10 ** k
        if all(abs(b * f - round(b * f)) <= 1e-9 * max(1.0, abs(b * f)) for b in bounds):
            return k, False
    return finest, True


def tina_text(net: MissionNet) -> str:
    """The net in TINA's ``.net`` format, each transition with its static interval in integer
    time (TINA's grammar takes unsigned integer bounds): the time unit, ``10**-k`` s, is said
    in a comment, and so is an outward rounding when the bounds are finer than a millisecond.

    The net written is the one validation proves, :meth:`MissionNet.observed`: with a
    control period, each time-driven transition's firing waits in ``<id>_pending`` for
    ``settle_<id>`` (``[0, P]``), the next observation.

    Raises
    ------
    ExportError
        For an empty interval (earliest after latest), which TINA cannot express.
    """
    net = net.observed()
    for t in net.transitions.values():
        lo, hi = t.interval
        if lo > hi or lo < 0 or not math.isfinite(lo):
            raise ExportError(f"transition {t.id}: interval [{lo:g}, {hi:g}] is empty or "
                              "negative; TINA cannot express it")
    k, rounded = tina_scale(net)
    f = 10 ** k
    unit = "1 s" if k == 0 else f"{10.0 ** -k:g} s"
    lines = [f"# Go-Zone mission net {net.name}: time unit {unit} "
             f"(interval bounds are integers of that unit)"]
    if net.control_period > 0:
        lines.append(f"# control period {net.control_period:g} s: a timed firing takes effect "
                     "at the next observation (settle_* transitions)")
    if rounded:
        lines.append("# bounds finer than that unit were rounded outward (earliest down, "
                     "latest up)")
    lines.append(f"net {_tina_name(net.name)}")
    for p in net.places.values():
        lines.append(f"pl {_tina_name(p.id)}" + (f" ({p.tokens})" if p.tokens else ""))
    for t in net.transitions.values():
        lo, hi = t.interval
        a = math.floor(lo * f + 1e-9) if rounded else round(lo * f)
        if math.isinf(hi):
            interval = f"[{a},w["
        else:
            b = math.ceil(hi * f - 1e-9) if rounded else round(hi * f)
            interval = f"[{a},{b}]"

        def arcs(d):
            return " ".join(_tina_name(p) + (f"*{w}" if w != 1 else "") for p, w in d.items())
        lines.append(f"tr {_tina_name(t.id)} {interval} {arcs(t.inputs)} -> {arcs(t.outputs)}")
    return "\n".join(lines) + "\n"


def _dot_id(name: str) -> str:
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _guard_label(t) -> str:
    g = t.guard
    if g is None:
        return "true"
    d = g.to_dict()
    k = d["kind"]
    if k == "elapsed":
        return f"t = {d['seconds']:g} s"
    if k == "timeout":
        return f"timeout {d['seconds']:g} s"
    if k == "elapsed_as":
        return f"t = duration {d['source'][0]}->{d['source'][1]}"
    if k == "sensor_lost":
        return f"no fresh {d['sensor']} reading for {d['seconds']:g} s"
    if k == "shallow":
        return f"shallower than {d['depth']:g} m"
    if k == "mission_time":
        return f"mission time {d['seconds']:g} s"
    way = d["going"] or "either way"
    if k == "near_side":
        return f"near side of {d['depth']:g} m ({way})"
    return f"crosses {d['depth']:g} m {way}"


def _action_label(t) -> str:
    a = t.action
    if a is None:
        return ""
    d = a.to_dict()
    if d["kind"] == "steer":
        s = f"steer {d['heading']:g}° at {d['speed']:g} m/s"
    elif d["kind"] == "done":
        s = "stop (done)"
    else:
        s = "stop, surface"
    if d.get("measure"):
        s += f"; keep {d['measure']}"
    return s


def dot_text(net: MissionNet, faults: bool = True) -> str:
    """The net as a Graphviz digraph: places as circles (a dot per token), transitions as
    boxes labelled with their interval, guard and action; timeouts dashed, forbidden places
    red, ``done`` green.

    Parameters
    ----------
    net : MissionNet
    faults : bool
        Draw the fault transitions (a sensor lost, too shallow, the endurance clock: four or
        more boxes per step place). False leaves them out and draws instead one dashed
        orange edge per step, from the step's place to ``abort``, labelled ``fault`` (its
        tooltip names the faults): the drawing of the mission, not the proof's net. The
        PNML and TINA exports always hold every transition.

    Examples
    --------
    >>> from reasoning.plan import Plan
    >>> from petri.mission_net import build_mission_net
    >>> p = Plan.from_dict({"query": "q", "start": "a", "steps": [{"from": "a", "to": "b",
    ...     "kind": "leg", "cycle": None, "lap": None, "heading": 0, "cost": 1,
    ...     "until": {"elapsed": 60}}]})
    >>> net = build_mission_net(p)
    >>> "fault_1_shallow" in dot_text(net), "fault_1_shallow" in dot_text(net, faults=False)
    (True, False)
    """
    out = [f"digraph {_dot_id(net.name)} {{", "  rankdir=LR;",
           '  node [fontname="Helvetica", fontsize=10];',
           '  edge [fontname="Helvetica", fontsize=9];']
    left_out = [t for t in net.transitions.values() if t.role == "fault"] if not faults else []
    if left_out:
        note = (f"{len(left_out)} fault transitions left out: a dashed edge to abort per "
                "step stands for them")
        out.append(f"  label={_dot_id(note)};")
        out.append("  labelloc=t;")
    for p in net.places.values():
        tokens = "●" * p.tokens if p.tokens <= 3 else str(p.tokens)
        label = p.id + (f"\n{tokens}" if tokens else "")
        style = ""
        if p.id in net.forbidden:
            style = ', color=red, fontcolor=red'
        elif p.role == "done":
            style = ', color=darkgreen, penwidth=2'
        elif p.role == "abort":
            style = ', color=orange3, penwidth=2'
        elif p.role == "stranded":
            style = ', color=red, style=dashed'
        out.append(f"  {_dot_id(p.id)} [shape=circle, label={_dot_id(label)}{style}];")
    for t in net.transitions.values():
        if t.role == "fault" and not faults:
            continue
        lo, hi = t.interval
        interval = f"[{lo:g}, {'∞' if math.isinf(hi) else f'{hi:g}'}]"
        label = "\n".join(x for x in (t.id, interval, _guard_label(t), _action_label(t)) if x)
        style = ", style=dashed" if t.role == "timeout" else ""
        out.append(f"  {_dot_id(t.id)} [shape=box, height=0.3, label={_dot_id(label)}{style}];")
        for p, w in t.inputs.items():
            out.append(f"  {_dot_id(p)} -> {_dot_id(t.id)}" + (f" [label={w}]" if w != 1 else "") + ";")
        for p, w in t.outputs.items():
            out.append(f"  {_dot_id(t.id)} -> {_dot_id(p)}" + (f" [label={w}]" if w != 1 else "") + ";")
    if left_out:
        out += _fault_edges(net, left_out)
    out.append("}")
    return "\n".join(out) + "\n"


def _fault_edges(net: MissionNet, left_out: list) -> list:
    """One dashed edge per step from its place to abort, for the fault transitions left out
    (a step that arms has two places with faults: the edge leaves the step's own place)."""
    reasons: dict = {}
    for t in left_out:
        reasons.setdefault(t.step, []).append(t.fault or t.id)
    lines = []
    for step, why in sorted(reasons.items()):
        place = next((p.id for p in net.places.values() if p.role == "step" and p.step == step),
                     None)
        if place is None:
            continue
        tip = "faults: " + ", ".join(dict.fromkeys(w.replace("_", " ") for w in why))
        lines.append(f"  {_dot_id(place)} -> {_dot_id(net.abort)} [style=dashed, "
                     f"color=orange3, fontcolor=orange3, label=\"fault\", "
                     f"tooltip={_dot_id(tip)}];")
    return lines


def dot_available() -> Optional[str]:
    """The path of Graphviz's ``dot`` program, or None."""
    return shutil.which("dot")


def render_svg(dot: str, timeout: float = 60.0) -> bytes:
    """SVG from DOT text with the ``dot`` program (:func:`render_dot`)."""
    return render_dot(dot, "svg", timeout)


def render_dot(dot: str, fmt: str, timeout: float = 60.0) -> bytes:
    """A drawing in Graphviz output format ``fmt`` (``svg``, ``pdf``, ``png``) from DOT text,
    with the ``dot`` program.

    Raises
    ------
    RuntimeError
        When ``dot`` is missing or fails.
    """
    exe = dot_available()
    if exe is None:
        raise RuntimeError("Graphviz's dot program is not installed (apt-get install graphviz)")
    p = subprocess.run([exe, f"-T{fmt}"], input=dot.encode("utf-8"), capture_output=True,
                       timeout=timeout)
    if p.returncode != 0:
        raise RuntimeError(f"dot failed: {p.stderr.decode(errors='replace').strip()}")
    return p.stdout
