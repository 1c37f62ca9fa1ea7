"""Plots that tell the story (issue 17, item 7), judged on matplotlib's artists, not pixels.

The ty_colo experiment ("loop small_l 2 times then loop big_l 2 times") flown done, aborted
(the echosounder lost from 400 s) and grounded (readings 3 m too deep from 300 s); what each
plot should show is worked out here from the plan, the report and the mission, not from the
plotting code: where the vehicle was when the supervisor aborted, the laps the run entered,
the zones that share a spot.
"""

from __future__ import annotations

import contextlib
import io
import re
import types
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from bathymetry import Bathymetry
from bathymetry.chart import LAND_COLOUR, distinct_colours
from gozone_runtime.plot import simulation_figure
from gozone_runtime.simulate import SimOptions, simulate
from gozone_runtime.timeline import simulation_firings, timeline_figure
from petri.mission_net import build_mission_net
from reasoning import Reasoner, load_mission
from vehicles.faults import parse_fault

ROOT = Path(__file__).resolve().parent.parent
TY_COLO = ROOT / "examples" / "ty_colo.yaml"
EXPERIMENT = "loop small_l 2 times then loop big_l 2 times"
SHORT = "loop small_l 1 time"  # for the command line: a shorter net to validate


@pytest.fixture(scope="module")
def world():
    mission = load_mission(TY_COLO)
    with Reasoner(mission) as r:
        plan = r.query(EXPERIMENT)
    net = build_mission_net(plan, mission)
    return mission, plan, net, Bathymetry.load(mission.bathymetry)


def _fly(world, *faults):
    mission, plan, net, bathy = world
    z = mission.zones[plan.start]
    options = SimOptions(faults=tuple(parse_fault(f) for f in faults))
    return simulate(net, (z.east, z.north), bathy, options)


@pytest.fixture(scope="module")
def done(world):
    report = _fly(world)
    assert report.status == "done"
    return report


@pytest.fixture(scope="module")
def aborted(world):
    report = _fly(world, "echosounder@400+60")
    assert report.status == "aborted" and report.cause == "echosounder_lost"
    return report


@pytest.fixture(scope="module")
def grounded(world):
    report = _fly(world, "echosounder-bias@300:3")
    assert report.status == "grounded" and report.grounded
    return report


def _figure(world, report):
    mission, _, net, bathy = world
    fig = simulation_figure(mission, net, bathy, report)
    fig.canvas.draw()
    return fig, fig.axes[0], fig.axes[-1]


def _legend(ax) -> list:
    legend = ax.get_legend()
    return [] if legend is None else [t.get_text() for t in legend.get_texts()]


def _entered_laps(plan, net, report) -> list:
    """The (cycle, lap) of every plan step the run entered, from its arrival firings (None for
    a step outside any lap: a transition, or a cycle's leg flown on the way)."""
    entered = {1} | {f["step"] + 1 for f in report.fired
                     if net.transitions[f["transition"]].role == "arrive"}
    steps = [plan.steps[i - 1] for i in sorted(entered) if i <= len(plan.steps)]
    return list(dict.fromkeys(None if s.lap is None else (s.cycle, s.lap) for s in steps))


# -- where and why a run ended ----------------------------------------------------------------

def test_an_aborted_run_is_marked_and_named_where_the_supervisor_aborted(world, aborted):
    fig, ax, _ = _figure(world, aborted)
    traj = aborted.trajectory.as_arrays()
    i = int(np.argmin(np.abs(traj["t"] - aborted.ended_at)))   # the sample nearest the abort
    where = np.array([traj["east"][i], traj["north"][i]])
    marks = [ln for ln in ax.get_lines() if ln.get_label().startswith("aborted")]
    assert len(marks) == 1
    at = np.array([marks[0].get_xdata()[0], marks[0].get_ydata()[0]])
    assert np.hypot(*(at - where)) < 0.5          # 0.8 m/s, samples 0.1 s apart
    assert "echosounder lost" in marks[0].get_label()
    texts = [t for t in ax.texts if t.get_gid() == "end"]
    assert len(texts) == 1 and "echosounder lost" in texts[0].get_text()
    assert np.allclose(texts[0].xy, at)
    # and it is not where the vehicle came to rest (the drift after the abort is drawn too)
    assert np.hypot(aborted.rest["east"] - at[0], aborted.rest["north"] - at[1]) > 1.0


def test_a_grounded_run_is_marked_and_named_where_it_ran_aground(world, grounded):
    fig, ax, _ = _figure(world, grounded)
    g = grounded.grounded
    marks = [ln for ln in ax.get_lines() if ln.get_label() == "grounded"]
    assert len(marks) == 1
    assert (marks[0].get_xdata()[0], marks[0].get_ydata()[0]) == (g["east"], g["north"])
    texts = [t for t in ax.texts if t.get_gid() == "end"]
    assert len(texts) == 1 and texts[0].get_text().startswith("grounded at")
    assert f"{g['t']:.0f} s" in texts[0].get_text()
    assert np.allclose(texts[0].xy, (g["east"], g["north"]))


def test_a_done_run_has_no_end_mark(world, done):
    _, ax, strip = _figure(world, done)
    assert not [t for t in ax.texts if t.get_gid() == "end"]
    assert not [ln for ln in ax.get_lines() if ln.get_marker() in ("D", "X")]
    assert not [p for p in strip.patches if p.get_gid() == "fault"]


def test_the_depth_trace_shades_the_fault_from_its_start_and_marks_the_abort(world, aborted):
    _, _, strip = _figure(world, aborted)
    fault = aborted.faults[0]
    spans = [p for p in strip.patches if p.get_gid() == "fault"]
    assert len(spans) == 1
    xs = strip.transData.inverted().transform(spans[0].get_verts())[:, 0]
    end = float(aborted.trajectory.as_arrays()["t"][-1])
    assert xs.min() == pytest.approx(fault.at) and xs.max() == pytest.approx(min(fault.end, end))
    assert f"fault {fault.text()}" in _legend(strip)
    aborts = [c for c in strip.collections if c.get_label().startswith("abort")]
    assert len(aborts) == 1 and "echosounder lost" in aborts[0].get_label()
    (x0, _), (x1, _) = aborts[0].get_segments()[0]
    timeout = load_mission(TY_COLO).safety.sensor_timeout
    # the abort comes after the fault's start, once the sensor has been silent long enough
    assert fault.at + timeout - 0.5 <= x0 == x1 <= fault.at + timeout + 1.0


# -- legends ----------------------------------------------------------------------------------

def _labelled(ax) -> set:
    drawn = list(ax.get_lines()) + list(ax.collections) + list(ax.patches)
    return {a.get_label() for a in drawn if a.get_label() and not a.get_label().startswith("_")}


def test_the_legend_lists_what_was_flown_and_nothing_else(world, aborted, done):
    mission, plan, net, _ = world
    _, ax, strip = _figure(world, aborted)
    laps = [f"{k[0]} lap {k[1]}" for k in _entered_laps(plan, net, aborted) if k]
    assert laps == ["small_l lap 1", "small_l lap 2"]          # big_l was never reached
    assert _legend(ax) == laps + ["start", "aborted: echosounder lost"]
    assert set(_legend(ax)) == _labelled(ax)
    assert set(_legend(strip)) == _labelled(strip)
    assert not any("timeout" in t or "clock" in t for t in _legend(strip))

    _, ax, strip = _figure(world, done)
    entered = _entered_laps(plan, net, done)
    expected = [f"{k[0]} lap {k[1]}" for k in entered if k]
    assert len(expected) == 4 and None in entered
    assert _legend(ax) == ["between cycles"] + expected + ["start"]
    assert set(_legend(strip)) == _labelled(strip) == {"echosounder", "arrivals", "armings",
                                                       "isobaths"}


# -- zone labels ------------------------------------------------------------------------------

def test_labels_of_zones_at_the_same_spot_do_not_overlap(world, done):
    mission = world[0]
    fig, ax, _ = _figure(world, done)
    spots: dict = {}
    for zid, z in mission.zones.items():
        spots.setdefault((z.east, z.north), []).append(zid)
    shared = [ids for ids in spots.values() if len(ids) > 1]
    assert sorted(map(sorted, shared)) == [["b1", "d1"], ["b2", "d2"]]
    renderer = fig.canvas.get_renderer()
    labels = {t.get_text(): t for t in ax.texts if t.get_text() in mission.zones}
    assert set(labels) == set(mission.zones)
    boxes = {k: t.get_window_extent(renderer) for k, t in labels.items()}
    for a, b in combinations(boxes, 2):
        assert not boxes[a].overlaps(boxes[b]), (a, b)
    for zid, t in labels.items():   # each label stays beside its zone
        x, y = ax.transData.transform((mission.zones[zid].east, mission.zones[zid].north))
        box = boxes[zid]
        assert box.x0 >= x and box.y0 >= y and box.y0 - y < 4 * box.height, zid


# -- colours ----------------------------------------------------------------------------------

def _visible_lines(ax) -> list:
    return [ln for ln in ax.get_lines() if ln.get_linestyle() not in ("None", "none", "")]


def test_no_two_lines_of_a_plot_share_a_colour(world, done, grounded):
    for report, tracks in ((done, 5), (grounded, 2)):   # the laps, and between cycles
        _, ax, strip = _figure(world, report)
        lines = _visible_lines(ax)
        assert len(lines) == tracks
        colours = [to_rgba(ln.get_color()) for ln in lines]
        assert len(set(colours)) == len(colours)
        strip_colours = [to_rgba(ln.get_color()) for ln in _visible_lines(strip)]
        strip_colours += [tuple(c.get_edgecolor()[0]) for c in strip.collections]
        assert len(set(strip_colours)) == len(strip_colours)
    assert len(set(distinct_colours(60))) == 60


def _land_colours(fig) -> set:
    fig.canvas.draw()
    found = set()
    for ax in fig.axes:
        for artist in list(ax.collections) + list(ax.get_children()):
            if artist.get_gid() == "land":
                found |= {tuple(float(v) for v in c) for c in artist.get_facecolor()
                          if c[3] > 0}
    return found


def test_land_has_the_same_colour_in_every_plot(world, done):
    from campaign.flights import CampaignSpec, SequentialExecutor, Setup, run_campaign, summarize
    from campaign.plot import campaign_figure
    from discover.plot import discovery_figure
    from petri.world import world_figure

    mission, plan, net, bathy = world
    assert bathy.land.any()
    land = {to_rgba(LAND_COLOUR)}
    figures = {"simulate": simulation_figure(mission, net, bathy, done)}
    z = mission.zones[plan.start]
    setup = Setup(net, (z.east, z.north), bathy)
    rows = run_campaign(setup, CampaignSpec(), 2, 0, SequentialExecutor())
    figures["campaign"] = campaign_figure(mission, setup, rows, summarize(rows))
    grid = types.SimpleNamespace(x=bathy.x, y=bathy.y, z=bathy.depths)
    found = {"grid": grid, "cycles": [], "transitions": [], "coverage": {"fraction": 0.0}}
    figures["discover"] = discovery_figure(bathy, found, [1.0], 2.0)
    # a proof in the world of 19 steps, drawn: land too, and 19 sets in 19 colours
    shape = (8, 8)
    steps = []
    for k in range(19):
        cells = np.zeros(shape, dtype=bool)
        cells[k % 8, k // 8] = True
        steps.append(types.SimpleNamespace(cells=cells, extent=((-40, -40), (130, 120))))
    proof = types.SimpleNamespace(
        raster=types.SimpleNamespace(x0=-40.0, y0=-40.0, shape=shape, cell=(20.0, 20.0)),
        steps=steps, problems=[{"at": (10.0, 10.0)}], status="unsafe",
        assumptions=types.SimpleNamespace(min_depth=0.5))
    figures["validate"] = world_figure(proof, bathy, plan=plan,
                                       zones={k: (v.east, v.north)
                                              for k, v in mission.zones.items()})
    for name, fig in figures.items():
        assert _land_colours(fig) == land, name
    meshes = [c for c in figures["validate"].axes[0].collections
              if type(c).__name__ == "QuadMesh"]
    step_colours = [tuple(c.cmap(0.5)) for c in meshes]
    assert len(step_colours) == 19 and len(set(step_colours)) == 19


# -- net --dot --no-faults --------------------------------------------------------------------

def _gozone(*argv):
    from cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def _boxes(dot: str) -> set:
    return set(re.findall(r'^\s*"([^"]+)" \[shape=box', dot, re.M))


def test_net_dot_no_faults_draws_one_abort_edge_per_step(world, tmp_path):
    from petri.export import dot_text

    _, plan, net, _ = world
    full_text, lean_text = dot_text(net), dot_text(net, faults=False)
    faults = {t.id for t in net.transitions.values() if t.role == "fault"}
    assert len(faults) > 4 * len(plan.steps)
    assert _boxes(full_text) == set(net.transitions)
    assert _boxes(lean_text) == set(net.transitions) - faults
    assert not any(f'"{f}"' in lean_text for f in faults)
    edges = re.findall(r'^\s*"([^"]+)" -> "abort" \[style=dashed[^]]*label="fault"', lean_text,
                       re.M)
    step_places = {p.step: p.id for p in net.places.values() if p.role == "step"}
    assert sorted(edges) == sorted(step_places[i] for i in range(1, len(plan.steps) + 1))
    assert any(net.transitions[b].role == "timeout" for b in _boxes(lean_text))
    # the command writes that drawing (its timeouts are the world's: the nodes are the same),
    # and a PNML that is whole
    lean, pnml = tmp_path / "lean.dot", tmp_path / "n.pnml"
    code, out, err = _gozone("net", TY_COLO, EXPERIMENT, "--dot", lean, "--no-faults",
                             "--pnml", pnml)
    assert code == 0, err
    written = lean.read_text()
    assert _boxes(written) == _boxes(lean_text)
    assert sorted(re.findall(r'^\s*"([^"]+)" -> "abort" \[style=dashed', written, re.M)) == \
        sorted(edges)
    assert all(f'"{f}"' in pnml.read_text() for f in faults)
    code, _, err = _gozone("net", TY_COLO, EXPERIMENT, "--no-faults")
    assert code == 2 and err.startswith("gozone: error: ") and "--dot" in err


def test_net_svg_without_faults_is_far_smaller(world):
    from petri.export import dot_available, dot_text, render_svg

    if dot_available() is None:
        pytest.skip("Graphviz's dot is not installed")
    net = world[2]

    def size(svg: bytes):
        w, h = re.search(rb'<svg width="([\d.]+)pt" height="([\d.]+)pt"', svg[:2000]).groups()
        return float(w) * float(h)

    full, lean = render_svg(dot_text(net)), render_svg(dot_text(net, faults=False))
    assert size(lean) < 0.5 * size(full)
    assert len(lean) < 0.5 * len(full)


# -- the timeline -----------------------------------------------------------------------------

def _bars(fig):
    ax = fig.axes[0]
    (bars,) = [c for c in ax.containers if c.get_label() == "_steps"]
    return ax, list(bars)


def test_the_timeline_has_one_bar_per_step_entered(world, done, aborted):
    _, plan, net, _ = world
    for report in (done, aborted):
        firings = simulation_firings(report)
        arrivals = [t for t, tid in firings if net.transitions[tid].role == "arrive"]
        fig = timeline_figure(net, firings, end=report.sim_time, faults=report.faults,
                              status=report.status, cause=report.cause)
        ax, bars = _bars(fig)
        entered = min(len(arrivals) + 1, len(plan.steps))
        assert len(bars) == entered
        starts = [b.get_x() for b in bars]
        assert starts == pytest.approx([0.0] + arrivals[:entered - 1])
        for b, stop in zip(bars, arrivals):
            assert b.get_x() + b.get_width() == pytest.approx(stop)
    # the aborted run: its last bar ends at the abort, marked and named
    abort_t = next(t for t, tid in firings if net.abort in net.transitions[tid].outputs)
    last = bars[-1]
    assert last.get_x() + last.get_width() == pytest.approx(abort_t)
    texts = [t for t in ax.texts if t.get_gid() == "abort"]
    assert len(texts) == 1 and "echosounder lost" in texts[0].get_text()
    spans = [p for p in ax.patches if p.get_gid() == "fault"]
    assert len(spans) == 1
    xs = ax.transData.inverted().transform(spans[0].get_verts())[:, 0]
    assert xs.min() == pytest.approx(aborted.faults[0].at)


def test_simulate_and_run_write_the_timeline_and_refuse_a_bad_one_first(tmp_path):
    png, svg = tmp_path / "t.png", tmp_path / "t.svg"
    code, out, err = _gozone("simulate", TY_COLO, SHORT, "--timeline", png)
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"timeline: {png}" in out
    code, out, err = _gozone("run", TY_COLO, SHORT, "--vehicle", "sim", "--journal",
                             tmp_path / "r.journal", "--fault", "echosounder@100+60",
                             "--timeline", svg)
    assert code == 1, err
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    for bad, said in ((tmp_path / "t.txt", "'.txt'"), (tmp_path / "nope", "no extension"),
                      (tmp_path / "absent" / "t.png", "no such folder")):
        code, out, err = _gozone("simulate", TY_COLO, EXPERIMENT, "--timeline", bad)
        assert code == 2 and out == "" and said in err, err
        assert err.startswith("gozone: error: ") and err.count("\n") == 1
        assert not Path(bad).exists()


def test_the_ground_station_draws_land_in_the_plots_colour():
    assets = ROOT / "gozone_runtime" / "station_assets"
    js, css = (assets / "station.js").read_text(), (assets / "station.css").read_text()
    land_js = re.search(r'if \(d <= 0\) return "(#[0-9a-fA-F]{6})"', js).group(1)
    land_css = re.search(r"\.key\.land \{ background: (#[0-9a-fA-F]{6}); \}", css).group(1)
    assert to_rgba(land_js) == to_rgba(land_css) == to_rgba(LAND_COLOUR)
