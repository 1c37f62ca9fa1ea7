"""``gozone certify``: prove with interval arithmetic that a mission's cycles are stable.

DESIGN sections 8 and 10.

Registered by :func:`gozone_runtime.cli.build_parser`. ``cmd_certify(args, out)`` returns the
exit code: 0 every cycle asked for is certified, 1 one is not (the first failing check is
named), 2 bad input. ``-o MISSION_OUT.yaml`` writes a copy of the mission with its
``stability:`` map added or updated. The method is :mod:`discover.certify`'s.
"""

from __future__ import annotations

import argparse
import math
import os
import re

from .cli import _non_negative

__all__ = ["register", "cmd_certify", "write_stability"]




def _heading_error(text: str) -> float:
    v = _non_negative(text)
    if v >= 45.0:
        raise argparse.ArgumentTypeError(f"expected degrees below 45, got {text}")
    return v


def register(sub) -> None:
    """Add ``certify`` to the ``gozone`` parser's subparsers ``sub``."""
    c = sub.add_parser(
        "certify", help="prove that cycles are contractions (interval arithmetic, codac)",
        description="Prove, for every heading within --heading-error and every bottom within "
                    "--depth-error of the bathymetry, that each cycle's lap map is a "
                    "contraction on a region around its fixed point. Exit 0: all certified; "
                    "1: one is not (the first failing check is named).")
    c.add_argument("mission", metavar="MISSION")
    c.add_argument("cycles", metavar="CYCLE", nargs="*", help="cycles to certify (default all)")
    c.add_argument("--bathymetry", metavar="F", help="the bottom (default: the mission's)")
    c.add_argument("--heading-error", metavar="DEG", type=_heading_error, default=0.0,
                   help="compass bias on every leg, degrees (default 0)")
    c.add_argument("--depth-error", metavar="M", type=_non_negative, default=0.0,
                   help="offset of the bottom on every crossing, metres (default 0)")
    c.add_argument("-o", "--output", metavar="MISSION_OUT.yaml",
                   help="write the mission with its stability: map added or updated")
    c.add_argument("--json", action="store_true", help="print one JSON document")
    c.set_defaults(run=cmd_certify)


def cmd_certify(args, out) -> int:
    from reasoning import load_mission

    from .cli import EXIT_NEGATIVE, EXIT_OK, UsageError, _bathymetry

    mission = load_mission(args.mission)
    seen = set()
    for cid in args.cycles:
        if cid not in mission.cycles:
            known = ", ".join(mission.cycles)
            raise UsageError(f"{args.mission}: unknown cycle '{cid}' (cycles: {known})")
        if cid in seen:
            raise UsageError(f"cycle '{cid}' given twice")
        seen.add(cid)
    if args.output is not None and os.path.abspath(args.output) == os.path.abspath(args.mission):
        raise UsageError(f"{args.output}: -o must not overwrite the mission it reads")
    bathy = _bathymetry(args, mission)  # before codac: a NetCDF reader must load first

    from discover.certify import NotCertifiable, certify_cycle

    results = []
    for cid in args.cycles or list(mission.cycles):
        try:
            results.append(certify_cycle(mission, cid, bathy, args.heading_error,
                                         args.depth_error))
        except NotCertifiable as exc:
            raise UsageError(f"{args.mission}: {exc}") from None
    if args.output is not None:
        write_stability(args.mission, args.output, mission, results)
    certified = all(r.certified for r in results)
    if args.json:
        out.json({"status": "certified" if certified else "not_certified",
                  "heading_error": args.heading_error, "depth_error": args.depth_error,
                  "cycles": [r.to_dict() for r in results]})
    else:
        out.text(f"{mission.name}: heading error {args.heading_error:g} deg, depth error "
                 f"{args.depth_error:g} m")
        for r in results:
            d = r.to_dict()
            if r.certified:
                lo, hi = d["lap_factor"]
                out.text(f"  {r.id}: certified: lap factor in [{lo:.4g}, {hi:.4g}], capture "
                         f"radius {d['capture_radius']:.3g} m (around every zone), "
                         f"contraction <= {d['contraction']:.3g} over "
                         f"+/-{d['section_radius']:.3g} m of the isobath at {r.zone}")
                if d["zone_offset"] is not None and d["zone_offset"] > d["capture_radius"]:
                    out.text(f"    note: the certified cycle bounces up to "
                             f"{d['zone_offset']:.3g} m from the mission's zones")
            else:
                out.text(f"  {r.id}: NOT certified: {r.failed}: {r.reason}")
        if args.output is not None:
            out.text(f"wrote {args.output}")
    return EXIT_OK if certified else EXIT_NEGATIVE


# --- writing the stability: map back ---------------------------------------------------------

_TOP_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*:")


def _number(v) -> str:
    return "null" if v is None else repr(float(v))


def write_stability(source: str, target: str, mission, results) -> None:
    """Copy the mission file ``source`` to ``target`` with its ``stability:`` map updated.

    The rest of the file is kept as written, but for a relative ``bathymetry:`` path, which
    becomes absolute when ``target`` is in another folder (so that the copy still finds it).
    Entries of cycles not certified this time are kept; a cycle that failed gets
    ``certified: false`` (its numbers, from discovery, are kept). The result is read back with
    the mission loader.

    Raises
    ------
    UsageError
        ``target`` cannot be written, or the result does not load (a bug).
    """
    from reasoning import load_mission
    from reasoning.mission import CycleStability

    from .cli import UsageError

    with open(source, encoding="utf-8") as f:
        lines = f.read().splitlines()
    entries = dict(mission.stability)
    for r in results:
        if r.certified:
            entries[r.id] = CycleStability(float(r.to_dict()["lap_factor"][1]),
                                           float(r.to_dict()["capture_radius"]), True)
        else:
            old = entries.get(r.id, CycleStability())
            entries[r.id] = CycleStability(old.lap_factor, old.capture_radius, False)
    block = ["stability:"] + [
        f"  {cid}: {{lap_factor: {_number(s.lap_factor)}, capture_radius: "
        f"{_number(s.capture_radius)}, certified: {'true' if s.certified else 'false'}}}"
        for cid, s in entries.items()]
    # the old top-level stability: entry, its indented (or flow) continuation lines
    start = next((i for i, line in enumerate(lines) if _TOP_KEY.match(line)
                  and _TOP_KEY.match(line).group(1) == "stability"), None)
    if start is None:
        while lines and not lines[-1].strip():
            lines.pop()
        lines = lines + block
    else:
        end = start + 1
        last = start
        while end < len(lines):
            text = lines[end]
            if text.strip() and not text.startswith((" ", "\t", "#")):
                break
            if text.startswith((" ", "\t")) and text.strip() and not text.strip().startswith("#"):
                last = end
            end += 1
        lines = lines[:start] + block + lines[last + 1:]
    src_dir = os.path.dirname(os.path.abspath(source))
    dst_dir = os.path.dirname(os.path.abspath(target))
    if mission.bathymetry is not None and src_dir != dst_dir:
        for i, line in enumerate(lines):
            m = re.match(r"^bathymetry\s*:\s*(\S.*?)\s*(#.*)?$", line)
            if m:
                value = m.group(1).strip("'\"")
                if not os.path.isabs(value):  # the copy lives elsewhere: say where it is
                    moved = os.path.normpath(os.path.join(src_dir, value))
                    comment = f"   {m.group(2)}" if m.group(2) else ""
                    lines[i] = f"bathymetry: {_quoted(moved)}{comment}"
                break
    text = "\n".join(lines) + "\n"
    try:
        with open(target, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as exc:
        raise UsageError(f"{target}: cannot write: {exc.strerror or exc}") from None
    try:
        load_mission(target)
    except Exception as exc:  # pragma: no cover - a bug in the edit above
        raise UsageError(f"{target}: the mission written does not load: {exc}") from None


def _quoted(path: str) -> str:
    if re.fullmatch(r"[A-Za-z0-9_./+-]+", path):
        return path
    return "'" + path.replace("'", "''") + "'"
