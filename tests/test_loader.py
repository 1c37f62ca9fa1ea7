"""Mission loader (DESIGN section 2): every rule of format 1 is enforced with file, line and cause.

Error tests build a small valid mission, break exactly one thing, and check that the
:class:`MissionError` points at the line of the broken text (found with :func:`line_of`, never
hard-coded) and names the problem. Positive tests compare the loaded mission with an
independent reading of the same YAML (``yaml.safe_load``) and plain geometry.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from reasoning import MissionError, load_mission, parse_mission

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "ty_colo.yaml"

# A small valid mission: one triangular cycle a -> b -> c -> a and a dock outside it.
BASE = """\
gozone: 1
name: tri
speed: 2.0
zones:
  a: [0, 0]
  b: [30, 0]
  c: [30, 40]
  dock: [-10, -10]
cycles:
  tri_c:
    - {from: a, to: b, heading: 90, until: {elapsed: 10}}
    - {from: b, to: c, heading: 0, until: {crosses: 2.0, going: deeper}}
    - {from: c, to: a, heading: auto, until: {elapsed_as: [a, b]}}
transitions:
  - {from: a, to: dock, heading: auto, until: {elapsed: 5}}
"""


def line_of(text: str, needle: str, nth: int = 1) -> int:
    """1-based line of the ``nth`` occurrence of ``needle`` in ``text``."""
    pos = -1
    for _ in range(nth):
        pos = text.index(needle, pos + 1)
    return text.count("\n", 0, pos) + 1


def replaced(old: str, new: str, text: str = BASE) -> str:
    """``text`` with the single occurrence of ``old`` replaced by ``new``."""
    assert text.count(old) == 1, f"test set-up: {old!r} is not unique"
    return text.replace(old, new)


def mission_error(text: str, path: str = "m.yaml") -> MissionError:
    """The MissionError that parsing ``text`` raises (fails the test if it loads)."""
    with pytest.raises(MissionError) as info:
        parse_mission(text, path)
    err = info.value
    assert err.path == path
    assert str(err).startswith(f"{path}:{err.line}: ")
    return err


def assert_error(text: str, line: int, *words: str) -> MissionError:
    """Parsing ``text`` fails at ``line`` with a message holding every one of ``words``."""
    err = mission_error(text)
    assert err.line == line, f"line {err.line} != {line}: {err}"
    for w in words:
        assert w.lower() in err.message.lower(), f"{w!r} not in {err.message!r}"
    return err


def bearing(a, b) -> float:
    """Nautical bearing in degrees from point a to point b (0 = North, clockwise)."""
    return math.degrees(math.atan2(b[0] - a[0], b[1] - a[1])) % 360.0


def test_base_mission_is_valid():
    """The fixture every error test breaks is itself a valid mission."""
    m = parse_mission(BASE, "m.yaml")
    assert set(m.zones) == {"a", "b", "c", "dock"}


# --- duplicate and unknown keys ------------------------------------------------------------

def test_duplicate_top_level_key():
    """A second top-level `name` is refused at its own line."""
    text = BASE + "name: other\n"
    assert_error(text, line_of(text, "name: other"), "duplicate", "name")


def test_duplicate_nested_key():
    """A zone defined twice inside `zones` is refused at the second definition."""
    text = replaced("  b: [30, 0]\n", "  b: [30, 0]\n  a: [5, 5]\n")
    assert_error(text, line_of(text, "a: [5, 5]"), "duplicate", "'a'")


def test_duplicate_key_in_flow_mapping():
    """A leg written `{from: a, from: b, ...}` is refused."""
    text = replaced("{from: a, to: b,", "{from: a, from: b, to: b,")
    assert_error(text, line_of(text, "from: a, from: b"), "duplicate", "from")


def test_unknown_top_level_key():
    """A misspelt top-level key is refused and named."""
    text = BASE + "spede: 1.0\n"
    assert_error(text, line_of(text, "spede"), "unknown key", "spede")


def test_unknown_key_in_leg():
    """A leg with an extra key is refused and the key named."""
    text = replaced("heading: 90,", "heading: 90, colour: red,")
    assert_error(text, line_of(text, "colour"), "unknown key", "colour")


def test_unknown_key_in_until():
    """An `until` with an unknown key is refused and the key named."""
    text = replaced("{elapsed: 10}", "{elapsed: 10, after: 3}")
    assert_error(text, line_of(text, "after: 3"), "unknown key", "after")


# --- wrong types and values ----------------------------------------------------------------

def test_string_where_number():
    """`speed: fast` is not a number."""
    text = replaced("speed: 2.0", "speed: fast")
    assert_error(text, line_of(text, "speed: fast"), "speed", "number")


def test_quoted_number_is_text():
    """A quoted `'2.0'` is text, not a number."""
    text = replaced("speed: 2.0", "speed: '2.0'")
    assert_error(text, line_of(text, "speed: '2.0'"), "speed", "number")


def test_string_in_zone_position():
    """A zone position must be two numbers."""
    text = replaced("b: [30, 0]", "b: [thirty, 0]")
    assert_error(text, line_of(text, "thirty"), "zone b", "number")


def test_list_where_mapping():
    """`until: [10]` is a list where a mapping is required."""
    text = replaced("until: {elapsed: 10}", "until: [10]")
    assert_error(text, line_of(text, "until: [10]"), "until", "mapping", "list")


def test_mapping_where_list():
    """A zone written as a mapping instead of [east, north] is refused."""
    text = replaced("b: [30, 0]", "b: {east: 30, north: 0}")
    assert_error(text, line_of(text, "east: 30"), "zone b")


def test_boolean_where_number():
    """`speed: true` is a boolean, not a number."""
    text = replaced("speed: 2.0", "speed: true")
    assert_error(text, line_of(text, "speed: true"), "speed", "boolean")


def test_boolean_heading():
    """`heading: yes` is neither degrees nor `auto`."""
    text = replaced("heading: 90,", "heading: yes,")
    assert_error(text, line_of(text, "heading: yes"), "heading")


@pytest.mark.parametrize("special", [".nan", ".NaN", ".inf", "-.inf", "+.Inf"])
def test_nan_and_infinity_refused(special):
    """NaN and infinities are refused wherever a number is read."""
    text = replaced("speed: 2.0", f"speed: {special}")
    assert_error(text, line_of(text, f"speed: {special}"), "speed", "finite")


def test_infinite_zone_coordinate_refused():
    """An infinite zone coordinate is refused too."""
    text = replaced("c: [30, 40]", "c: [30, .inf]")
    assert_error(text, line_of(text, ".inf"), "zone c", "finite")


def test_overflowing_number_refused():
    """A literal too large for a float (1e999 reads as infinity) is refused."""
    text = replaced("c: [30, 40]", "c: [30, 1e999]")
    assert_error(text, line_of(text, "1e999"), "zone c")


def test_huge_integer_version_is_a_mission_error():
    """A 5000-digit `gozone:` value is a MissionError, not a Python ValueError."""
    text = replaced("gozone: 1", "gozone: " + "9" * 5000)
    assert_error(text, 1, "gozone")


@pytest.mark.parametrize("speed", ["0", "0.0", "-1", "-0.5"])
def test_speed_must_be_positive(speed):
    """Zero, negative or vanishing cruise speed is refused (reasoning.limits.MIN_SPEED)."""
    text = replaced("speed: 2.0", f"speed: {speed}")
    assert_error(text, line_of(text, f"speed: {speed}"), "speed", "at least 0.001")


@pytest.mark.parametrize("heading", ["360", "360.0", "-0.5", "-90", "720"])
def test_heading_out_of_range(heading):
    """A heading outside [0, 360) is refused."""
    text = replaced("heading: 90,", f"heading: {heading},")
    assert_error(text, line_of(text, f"heading: {heading},"), "heading")


def test_heading_just_below_360_accepted():
    """359.999 is inside [0, 360)."""
    m = parse_mission(replaced("heading: 90,", "heading: 359.999,"), "m.yaml")
    assert m.cycles["tri_c"].legs[0].heading == pytest.approx(359.999)


@pytest.mark.parametrize("until", ["{elapsed: 0}", "{elapsed: -3}", "{crosses: 0}",
                                   "{crosses: -1.5}"])
def test_until_values_must_be_positive(until):
    """Elapsed seconds and isobath depths must be > 0."""
    text = replaced("{elapsed: 10}", until)
    assert_error(text, line_of(text, until), "until")


# --- zones, cycles, transitions, start -----------------------------------------------------

def test_unknown_zone_in_leg():
    """A leg to an undefined zone names the leg and the zone (DESIGN's own example)."""
    text = replaced("{from: b, to: c, heading: 0", "{from: b, to: c9, heading: 0")
    err = assert_error(text, line_of(text, "to: c9"), "unknown zone 'c9'", "b -> c9")
    assert str(err).startswith(f"m.yaml:{err.line}: ")


def test_unknown_zone_in_transition():
    """A transition to an undefined zone is refused."""
    text = replaced("{from: a, to: dock,", "{from: a, to: pier,")
    assert_error(text, line_of(text, "to: pier"), "unknown zone 'pier'", "transition")


def test_unknown_zone_as_start():
    """`start` must name a zone of the mission."""
    text = BASE + "start: nowhere\n"
    assert_error(text, line_of(text, "start: nowhere"), "start", "unknown zone 'nowhere'")


def test_unclosed_cycle():
    """A cycle whose last leg does not return to its first zone is refused."""
    text = replaced("    - {from: c, to: a, heading: auto, until: {elapsed_as: [a, b]}}\n", "")
    assert_error(text, line_of(text, "{from: b, to: c"), "cycle tri_c", "loop")


def test_leg_not_starting_where_previous_ended():
    """Each leg's `from` must be the previous leg's `to`."""
    text = replaced("{from: b, to: c,", "{from: a, to: c,")
    assert_error(text, line_of(text, "{from: a, to: c,"), "cycle tri_c", "previous leg")


def test_zone_in_two_cycles():
    """A zone belongs to one cycle at most."""
    text = replaced("transitions:\n", "  other:\n"
                    "    - {from: a, to: dock, heading: 0, until: {elapsed: 1}}\n"
                    "    - {from: dock, to: a, heading: 0, until: {elapsed: 1}}\n"
                    "transitions:\n")
    text = text.replace("  - {from: a, to: dock, heading: auto, until: {elapsed: 5}}\n", "")
    err = assert_error(text, line_of(text, "{from: a, to: dock"), "zone a", "tri_c")
    assert "other" in err.message


def test_until_with_no_condition():
    """An empty `until` holds none of elapsed / elapsed_as / crosses."""
    text = replaced("{elapsed: 10}", "{}")
    assert_error(text, line_of(text, "until: {}"), "until", "exactly one")


def test_until_with_two_conditions():
    """An `until` holding two conditions is refused."""
    text = replaced("{elapsed: 10}", "{elapsed: 10, crosses: 1.0}")
    assert_error(text, line_of(text, "crosses: 1.0"), "until", "exactly one")


def test_going_must_be_deeper_or_shallower():
    """`going: up` is refused; only deeper and shallower exist."""
    text = replaced("going: deeper", "going: up")
    assert_error(text, line_of(text, "going: up"), "going", "deeper", "shallower")


def test_going_without_crosses():
    """`going` only makes sense with an isobath crossing."""
    text = replaced("{elapsed: 10}", "{elapsed: 10, going: deeper}")
    assert_error(text, line_of(text, "elapsed: 10, going"), "going")


def test_elapsed_as_unknown_leg():
    """`elapsed_as` must name an existing leg or transition (b -> a is none)."""
    text = replaced("elapsed_as: [a, b]", "elapsed_as: [b, a]")
    assert_error(text, line_of(text, "elapsed_as: [b, a]"), "elapsed_as", "b -> a")


def test_elapsed_as_unknown_zone():
    """`elapsed_as` naming a zone that does not exist is refused."""
    text = replaced("elapsed_as: [a, b]", "elapsed_as: [a, q]")
    assert_error(text, line_of(text, "elapsed_as: [a, q]"), "elapsed_as")


def test_elapsed_as_naming_a_transition_accepted():
    """`elapsed_as` may name a transition (it is a step of the mission)."""
    m = parse_mission(replaced("elapsed_as: [a, b]", "elapsed_as: [a, dock]"), "m.yaml")
    assert m.cycles["tri_c"].legs[2].until.source == ("a", "dock")


# --- YAML-level attacks and malformed files ------------------------------------------------

def billion_laughs(levels: int = 9) -> str:
    """The classic alias bomb: 10 ** levels strings from a few hundred bytes."""
    out = ['gozone: 1', 'l0: &l0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels + 1):
        out.append(f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 10) + "]")
    return "\n".join(out) + "\n"


def test_alias_bomb_fails_fast():
    """A billion-laughs document is refused in well under a second, at an alias line."""
    text = billion_laughs()
    t0 = time.perf_counter()
    err = mission_error(text)
    elapsed = time.perf_counter() - t0
    assert elapsed < 1.0, f"took {elapsed:.2f} s"
    assert "alias" in err.message.lower()
    assert err.line is not None and line_of(text, "*l0") <= err.line <= text.count("\n")


def test_alias_bomb_as_mission_value_fails_fast():
    """The bomb placed where the mission reads a value (transitions) is refused too."""
    laughs = billion_laughs(8).replace("gozone: 1\n", "")
    text = BASE.replace("transitions:\n  - {from: a, to: dock, heading: auto, until: "
                        "{elapsed: 5}}\n", "") + "bomb_defs: " + "\n".join(
        "  " + ln for ln in ("\n" + laughs).splitlines()) + "\ntransitions: *l8\n"
    t0 = time.perf_counter()
    err = mission_error(text)
    assert time.perf_counter() - t0 < 1.0
    assert "alias" in err.message.lower()
    assert line_of(text, "*l0") <= err.line <= text.count("\n")


def test_ordinary_aliases_accepted():
    """A modest, legitimate alias (a shared `until`) loads and is read at both uses."""
    text = replaced("until: {elapsed: 10}", "until: &ten {elapsed: 10}")
    text = replaced("until: {elapsed: 5}", "until: *ten", text)
    m = parse_mission(text, "m.yaml")
    assert m.transitions[0].until.seconds == 10.0


def test_recursive_alias():
    """An alias inside its own anchor is refused at its line."""
    text = BASE + "origin: &o {lat: *o, lon: 0}\n"
    assert_error(text, line_of(text, "*o"), "alias")


def test_unknown_alias():
    """An alias to an anchor never defined is a MissionError."""
    text = BASE + "origin: *nowhere\n"
    err = mission_error(text)
    assert err.line == line_of(text, "*nowhere")


_DEEP_SCRIPT = r"""
import sys
sys.path.insert(0, {root!r})
from reasoning import parse_mission, MissionError
for text in ("[" * 100000, "{{a: " * 100000, "gozone: 1\nx: " + "[" * 100000 + "]" * 100000):
    try:
        parse_mission(text, "deep.yaml")
    except MissionError as e:
        print("MissionError", e.line)
    else:
        print("loaded")
"""


def test_deeply_nested_document_does_not_crash():
    """100000 levels of `[` (and of `{a: `) give MissionErrors; the interpreter survives.

    Run in a child interpreter so that a crash would fail this test, not the whole run.
    """
    proc = subprocess.run([sys.executable, "-c", _DEEP_SCRIPT.format(root=str(ROOT))],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.split("\n")
    assert [ln.split()[0] for ln in lines if ln] == ["MissionError"] * 3, proc.stdout
    assert all(ln.split()[1] != "None" for ln in lines if ln)


def test_multiple_documents():
    """A second YAML document in the file is refused at its `---`."""
    text = BASE + "---\n" + BASE
    assert_error(text, line_of(text, "---"), "document")


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "~\n", "null\n"])
def test_empty_file(text, tmp_path):
    """An empty (or null-only) file is refused, through the file loader as well."""
    err = mission_error(text)
    assert "empty" in err.message.lower()
    p = tmp_path / "empty.yaml"
    p.write_text(text)
    with pytest.raises(MissionError) as info:
        load_mission(p)
    assert info.value.path == str(p)


def test_not_utf8(tmp_path):
    """Bytes that are not UTF-8 are refused with the line where they are."""
    data = BASE.replace("name: tri", "name: tri\n# caf\xe9").encode("latin-1")
    p = tmp_path / "latin1.yaml"
    p.write_bytes(data)
    with pytest.raises(MissionError) as info:
        load_mission(p)
    assert info.value.path == str(p)
    assert info.value.line == BASE.count("\n", 0, BASE.index("name: tri")) + 2
    assert "utf-8" in info.value.message.lower()


def test_utf8_bom_accepted(tmp_path):
    """A UTF-8 byte-order mark is not an error."""
    p = tmp_path / "bom.yaml"
    p.write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    assert load_mission(p).name == "tri"


def test_missing_file(tmp_path):
    """A file that does not exist is a MissionError naming it, not an OSError."""
    p = tmp_path / "nope.yaml"
    with pytest.raises(MissionError) as info:
        load_mission(p)
    assert info.value.path == str(p)


def test_missing_gozone():
    """The format version is required."""
    text = replaced("gozone: 1\n", "")
    assert_error(text, 1, "gozone")


@pytest.mark.parametrize("version", ["2", "0", "'1'", "1.5", "one"])
def test_unsupported_version(version):
    """Only `gozone: 1` (an integer) is read by this Go-Zone."""
    text = replaced("gozone: 1", f"gozone: {version}")
    assert_error(text, line_of(text, "gozone:"), "gozone", "version")


@pytest.mark.parametrize("key", ["zones", "cycles", "name"])
def test_missing_required_section(key):
    """name, zones and cycles are required."""
    lines = BASE.splitlines(keepends=True)
    # drop the key and, for a section, its indented body
    out, skipping = [], False
    for ln in lines:
        if ln.startswith(f"{key}:"):
            skipping = True
            continue
        if skipping and ln.startswith(" "):
            continue
        skipping = False
        out.append(ln)
    text = "".join(out)
    assert f"{key}:" not in text
    err = mission_error(text)
    assert f"missing '{key}'" in err.message


# --- identifiers ---------------------------------------------------------------------------

@pytest.mark.parametrize("bad", ["1a", "_a", "a-b", "a.b", "a b", "é"])
def test_invalid_zone_identifier(bad):
    """Zone ids are `[A-Za-z][A-Za-z0-9_]*`: a digit or `_` first, or punctuation, is refused."""
    text = replaced("  dock: [-10, -10]", f'  "{bad}": [-10, -10]')
    text = text.replace("to: dock,", f'to: "{bad}",')
    assert_error(text, line_of(text, f'"{bad}": [-10'), "not a valid name")


def test_identifier_length_limit():
    """64 characters is the longest identifier; 65 is refused."""
    ok = "n" * 64
    assert parse_mission(replaced("name: tri", f"name: {ok}"), "m.yaml").name == ok
    text = replaced("name: tri", f"name: {ok}x")
    assert_error(text, line_of(text, "name: n"), "name", "not a valid name")


def test_long_zone_identifier_refused():
    """A 65-character zone id is refused at its line."""
    long_id = "z" * 65
    text = replaced("  dock: [-10, -10]", f"  {long_id}: [-10, -10]")
    text = text.replace("to: dock,", f"to: {long_id},")
    assert_error(text, line_of(text, long_id), "not a valid name")


def test_identifiers_are_case_sensitive():
    """`A` and `a` are two zones; a leg to `B` does not reach `b`."""
    text = replaced("  dock: [-10, -10]", "  dock: [-10, -10]\n  A: [1, 1]")
    m = parse_mission(text, "m.yaml")
    assert "A" in m.zones and "a" in m.zones and m.zones["A"].east == 1.0
    text = replaced("{from: a, to: b,", "{from: a, to: B,")
    assert_error(text, line_of(text, "to: B"), "unknown zone 'B'")


# --- tags ----------------------------------------------------------------------------------

@pytest.mark.parametrize("tagged", [
    "!!python/object:os.system {lat: 1}",
    "!!python/object/apply:os.system ['touch {marker}']",
    "!!python/name:os.system",
    "!custom {lat: 1, lon: 2}",
])
def test_python_and_custom_tags_refused(tagged, tmp_path):
    """Tags that could construct objects are refused, and nothing runs."""
    marker = tmp_path / "pwned"
    text = BASE + "origin: " + tagged.replace("{marker}", str(marker)) + "\n"
    err = assert_error(text, line_of(text, "origin:"), "tag")
    assert not marker.exists(), err


def test_standard_tags_accepted():
    """Explicit standard tags (`!!float`, `!!str`) are fine."""
    m = parse_mission(replaced("speed: 2.0", "speed: !!float 2.0"), "m.yaml")
    assert m.speed == 2.0
    m = parse_mission(replaced("name: tri", "name: !!str tri"), "m.yaml")
    assert m.name == "tri"


# --- positive cases ------------------------------------------------------------------------

def test_example_loads_with_its_counts():
    """examples/ty_colo.yaml loads; zones, cycles, legs and transitions match the YAML."""
    raw = yaml.safe_load(EXAMPLE.read_text())
    m = load_mission(EXAMPLE)
    assert m.name == raw["name"]
    assert list(m.zones) == list(raw["zones"])
    assert list(m.cycles) == list(raw["cycles"])
    assert len(m.transitions) == len(raw["transitions"])
    for cid, legs in raw["cycles"].items():
        assert [(s.source, s.target) for s in m.cycles[cid].legs] == \
            [(leg["from"], leg["to"]) for leg in legs]
        assert all(m.zones[z].cycle == cid for z in m.cycles[cid].zones)
    assert m.start == raw["start"]
    assert m.speed == raw["speed"]
    assert m.path == str(EXAMPLE)


def test_heading_auto_is_the_bearing():
    """`heading: auto` is the nautical bearing between the two zones' positions."""
    raw = yaml.safe_load(EXAMPLE.read_text())
    m = load_mission(EXAMPLE)
    autos = [s for s in m.steps if s.heading_auto]
    assert autos, "the example has an auto heading"
    for s in autos:
        expect = bearing(raw["zones"][s.source], raw["zones"][s.target])
        assert s.heading == pytest.approx(expect, abs=1e-9)
    # and on the fixture, in other quadrants: c (30, 40) -> a (0, 0) heads south-west
    tri = parse_mission(BASE, "m.yaml")
    leg = tri.cycles["tri_c"].legs[2]
    assert leg.heading == pytest.approx(bearing((30, 40), (0, 0)))
    assert 180.0 < leg.heading < 270.0
    assert tri.transitions[0].heading == pytest.approx(bearing((0, 0), (-10, -10)))


def test_heading_auto_between_coincident_zones_refused():
    """`auto` has no meaning between two zones at the same position."""
    text = replaced("dock: [-10, -10]", "dock: [0, 0]")
    assert_error(text, line_of(text, "to: dock, heading: auto"), "auto")


def test_default_cost_is_distance_over_speed():
    """Without `cost`, a step costs its Euclidean length divided by the mission speed."""
    raw = yaml.safe_load(EXAMPLE.read_text())
    m = load_mission(EXAMPLE)
    for s in m.steps:
        (e1, n1), (e2, n2) = raw["zones"][s.source], raw["zones"][s.target]
        assert s.cost == pytest.approx(math.hypot(e2 - e1, n2 - n1) / raw["speed"])


def test_default_speed_and_explicit_cost():
    """Speed defaults to 1 m/s; an explicit `cost` overrides the distance rule."""
    text = replaced("speed: 2.0\n", "")
    text = replaced("{from: b, to: c, heading: 0,", "{from: b, to: c, heading: 0, cost: 7.5,",
                    text)
    m = parse_mission(text, "m.yaml")
    assert m.speed == 1.0
    legs = m.cycles["tri_c"].legs
    assert legs[0].cost == pytest.approx(30.0)
    assert legs[1].cost == 7.5
    assert legs[2].cost == pytest.approx(50.0)


def test_negative_cost_refused():
    """An explicit negative cost is refused."""
    text = replaced("heading: 90,", "heading: 90, cost: -1,")
    assert_error(text, line_of(text, "cost: -1"), "cost")


def test_default_start_is_first_zone_of_first_cycle():
    """Without `start`, the mission starts at the first zone of the first cycle."""
    raw_text = EXAMPLE.read_text()
    text = "\n".join(ln for ln in raw_text.splitlines() if not ln.startswith("start:")) + "\n"
    raw = yaml.safe_load(text)
    assert "start" not in raw
    m = parse_mission(text, "ty.yaml")
    first_cycle = next(iter(raw["cycles"].values()))
    assert m.start == first_cycle[0]["from"]
    # with the cycles in the other order, the other cycle's first zone
    swapped = replaced("    - {from: a, to: b, heading: 90, until: {elapsed: 10}}\n"
                       "    - {from: b, to: c, heading: 0, until: {crosses: 2.0, going: deeper}}\n"
                       "    - {from: c, to: a, heading: auto, until: {elapsed_as: [a, b]}}\n",
                       "    - {from: b, to: c, heading: 0, until: {crosses: 2.0, going: deeper}}\n"
                       "    - {from: c, to: a, heading: auto, until: {elapsed_as: [a, b]}}\n"
                       "    - {from: a, to: b, heading: 90, until: {elapsed: 10}}\n")
    assert parse_mission(swapped, "m.yaml").start == "b"


def test_yaml_boolean_words_are_zone_names():
    """Zones called on, no, off, yes, true, null, Y, N are names, not booleans or nulls."""
    names = ["on", "no", "off", "yes", "true", "null", "Y", "N"]
    zones = "".join(f"  {n}: [{10 * i}, {i * i}]\n" for i, n in enumerate(names))
    legs = "".join(f"    - {{from: {a}, to: {b}, heading: 90, until: {{elapsed: 1}}}}\n"
                   for a, b in zip(names, names[1:] + names[:1]))
    text = f"gozone: 1\nname: no\nstart: off\nzones:\n{zones}cycles:\n  yes:\n{legs}"
    m = parse_mission(text, "m.yaml")
    assert list(m.zones) == names
    assert m.name == "no" and m.start == "off"
    assert list(m.cycles) == ["yes"]
    assert m.cycles["yes"].zones == tuple(names)
    assert all(isinstance(s.source, str) for s in m.steps)


def test_error_names_path_given_to_load_mission(tmp_path):
    """Errors from a file carry that file's path and the offending line."""
    p = tmp_path / "bad.yaml"
    text = replaced("{from: b, to: c, heading: 0", "{from: b, to: c9, heading: 0")
    p.write_text(text)
    with pytest.raises(MissionError) as info:
        load_mission(p)
    assert info.value.path == str(p)
    assert str(info.value).startswith(f"{p}:{line_of(text, 'to: c9')}: ")


# --- further rules of the format -------------------------------------------------------------

@pytest.mark.parametrize("old,new,needle,words", [
    ("{from: b, to: c,", "{from: b, to: b,", "{from: b, to: b,", ("another zone",)),
    ("transitions:\n  - {from: a, to: dock, heading: auto, until: {elapsed: 5}}\n",
     "transitions: {a: dock}\n", "transitions:", ("transitions", "list")),
    ("elapsed_as: [a, b]", "elapsed_as: [a, b], default: -1", "default: -1", ("default",)),
    ("elapsed_as: [a, b]", "elapsed_as: [a, b, c]", "elapsed_as: [a, b, c]", ("elapsed_as",)),
    ("elapsed_as: [a, b]", "elapsed_as: [c, a]", "elapsed_as: [c, a]", ("this very step",)),
    ("until: {elapsed: 10}", "until: {elapsed: 10}, timeout: 5", "timeout: 5", ("timeout",)),
    ("until: {elapsed: 10}", "until: yes", "until: yes", ("until", "boolean")),
    ("b: [30, 0]", "b: [30, 0, 0]", "b: [30, 0, 0]", ("zone b",)),
    ("heading: 90,", "heading: 0x5A,", "0x5A", ("heading",)),
])
def test_more_step_rules(old, new, needle, words):
    """Self-loops, a mapping of transitions, a negative default, a malformed or self-naming
    elapsed_as, a timeout below its elapsed time, a boolean until, a 3-number position and a
    hexadecimal heading are all refused at their line."""
    text = replaced(old, new)
    assert_error(text, line_of(text, needle), *words)


def test_zone_left_twice_in_one_cycle():
    """A cycle passing twice through the same zone is not one loop."""
    text = replaced("    - {from: c, to: a, heading: auto, until: {elapsed_as: [a, b]}}\n",
                    "    - {from: c, to: b, heading: 0, until: {elapsed: 1}}\n"
                    "    - {from: b, to: a, heading: 0, until: {elapsed: 1}}\n")
    assert_error(text, line_of(text, "{from: b, to: a"), "zone b", "twice")


@pytest.mark.parametrize("extra,words", [
    ("origin: {lat: 91, lon: 0}", ("lat",)),
    ("origin: {lat: 0, lon: -181}", ("lon",)),
    ("origin: {lat: 0}", ("lon",)),
    ("detection: {confirm: 0}", ("confirm",)),
    ("detection: {confirm: 2.5}", ("confirm",)),
    ("detection: {hysteresis: -0.1}", ("hysteresis",)),
    ("timeout_factor: 0.5", ("timeout_factor",)),
    ("timeout_factor: .inf", ("timeout_factor", "finite")),
])
def test_top_level_value_ranges(extra, words):
    """origin, detection and timeout_factor values are range-checked."""
    text = BASE + extra + "\n"
    assert_error(text, line_of(text, extra.split(":")[0] + ":"), *words)


def test_crlf_line_numbers():
    """Windows line endings do not shift the reported line."""
    text = replaced("{from: b, to: c, heading: 0", "{from: b, to: c9, heading: 0")
    err = mission_error(text.replace("\n", "\r\n"))
    assert err.line == line_of(text, "to: c9")


def test_block_style_leg_reports_the_value_line():
    """In a block-style leg, the error points at the line of the bad value."""
    text = replaced("    - {from: b, to: c, heading: 0, until: {crosses: 2.0, going: deeper}}\n",
                    "    - from: b\n      to: c\n      heading: 0\n      until:\n"
                    "        crosses: -2.0\n")
    assert_error(text, line_of(text, "crosses: -2.0"), "crosses")
