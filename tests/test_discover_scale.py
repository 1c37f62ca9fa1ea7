"""Discovery is scale-free: one shape at three scales (a 500 m lake, a 5 km basin, a 100 km
ocean basin) finds the same cycles, and a lap lasting days is chosen and flown.

The bottoms are one synthetic lake (:func:`discover.synthetic.polygon_bottom`) scaled by k
in the plane, its grid by k too (the same number of nodes) and its slope by 1/k: the depths,
hence the isobaths, are the same, so the lap map of the big one is exactly the small one's
scaled by k. Nothing in the test knows the defaults: they must come out scaled by themselves.
"""

from __future__ import annotations

import numpy as np
import pytest

from discover.scale import SurveyScale
from discover.search import SearchOptions, search
from discover.synthetic import polygon_bottom

SHORE = [(0, 0), (360, -20), (440, 160), (280, 300), (100, 260), (-40, 140)]
LISTS = [(45.0, 180.0, 315.0, 180.0), (90.0, 180.0, 315.0), (90.0, 315.0, 225.0),
         (90.0, 225.0, 315.0), (0.0, 135.0, 0.0, 225.0), (0.0, 90.0, 180.0, 270.0)]
SCALES = (1.0, 10.0, 200.0)  # 520 m, 5.2 km and 104 km across


def basin(k: float):
    return polygon_bottom([(x * k, y * k) for x, y in SHORE],
                          bounds=(-60 * k, -40 * k, 460 * k, 320 * k), resolution=4.0 * k,
                          slope=0.05 / k, max_depth=8.0, smooth=20.0 * k)


@pytest.fixture(scope="module")
def found():
    out = {}
    for k in SCALES:
        rejected: list = []
        cycles = search(basin(k), SearchOptions(isobaths=[2.0, 3.0], heading_lists=LISTS),
                        rejected=rejected)
        out[k] = (cycles, rejected)
    return out


def _key(c):
    return (c.isobath, tuple(c.headings))


def test_the_scale_is_the_cell_and_the_extent():
    for k in SCALES:
        s = SurveyScale.of(basin(k))
        assert s.cell == pytest.approx(4.0 * k)
        assert s.extent == pytest.approx(520.0 * k)


def test_the_same_shape_scaled_finds_the_same_cycles(found):
    small, _ = found[1.0]
    assert len(small) >= 4
    by_key = {_key(c): c for c in small}
    assert len(by_key) == len(small)
    for k in SCALES[1:]:
        cycles, _ = found[k]
        assert sorted(map(_key, cycles)) == sorted(by_key), k
        for c in cycles:
            ref = by_key[_key(c)]
            # bounces k times as far, within a tenth of a (scaled) cell
            np.testing.assert_allclose(np.asarray(c.bounces) / k, ref.bounces, atol=0.4)
            assert c.lap_factor == pytest.approx(ref.lap_factor, abs=1e-3)
            assert c.capture_radius / k == pytest.approx(ref.capture_radius, rel=0.02)


def test_the_same_shape_scaled_rejects_the_same_cycles_for_the_same_reasons(found):
    def reasons(rejected, k):
        return sorted((r["isobath"], tuple(r["headings"]), r["reason"],
                       None if r["value"] is None or r["reason"] in ("lap_factor", "angle")
                       else round(r["value"] / k, 0)) for r in rejected)

    small = reasons(found[1.0][1], 1.0)
    assert small  # the lists above do give cycles that the filters drop
    for k in SCALES[1:]:
        assert reasons(found[k][1], k) == small


def test_an_ocean_basin_cycle_of_days_is_chosen_and_flown():
    """At 100 km a lap lasts two days at 1 m/s: it must be kept, flown in the simulator and
    written, as the same cycle is on the lake."""
    from cli.survey import discover

    k = 200.0
    got = discover(basin(k), isobaths=[2.0], heading_lists=[LISTS[0]], max_cycles=1)
    assert [tuple(c.headings) for c in got["cycles"]] == [LISTS[0]]
    c = got["cycles"][0]
    assert c.period(1.0) > 36 * 3600  # more than a day and a half a lap
    assert c.perimeter > 150e3
    assert not [r for r in got["rejected"] if r["reason"] == "flight"]
    assert got["coverage"]["fraction"] > 0.05
