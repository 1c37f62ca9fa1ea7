"""gozone identify: the Folaga's parameters back from trials (the report's section 3.2.2).

The trials are flown by an implementation of eq. 3.6 written here (scipy's DOP853 at tight
tolerances, not the project's model), with known parameters, following the report's protocol:
straight runs at constant thrust then coasting, turns on the spot at constant pump command then
coasting; read by a compass (10 Hz, 1.5 deg noise) and a GPS (1 Hz, 0.5 m noise).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from vehicles.folaga_model import (FOLAGA_PARAMS, FolagaParams, ParamsError, load_params,
                                   read_parameter_file, save_params)
from vehicles.identify import IdentificationError, identify, read_csv_log, read_log

ROOT = Path(__file__).resolve().parents[1]
TRUE = (0.25, 0.3, 0.08, 2.5)          # p1, p2, p5, p6: not the defaults


def fly_trials(p=TRUE, seed=1, rate=10.0, gps_rate=1.0, gps_sigma=0.5, compass_sigma=1.5):
    """Eq. 3.6 (planar) under the protocol; rows (t, east, north, heading, u0, u1, true
    state) with noisy sensors (None where the GPS has no fix)."""
    from scipy.integrate import solve_ivp

    p1, p2, p5, p6 = p
    plan = []
    for u0 in (0.4, 0.7, 1.0):
        plan += [(40.0, u0, 0.0), (40.0, 0.0, 0.0)]
    for u1 in (0.3, 0.6, 1.0, -0.5, -1.0):
        plan += [(25.0, 0.0, u1), (25.0, 0.0, 0.0)]

    def f(t, s, u0, u1):
        _, _, psi, v, r = s
        return [v * math.sin(psi), v * math.cos(psi), r,
                p1 * u0 * abs(u0) - p2 * v * abs(v), p5 * u1 * abs(u1) - p6 * r * abs(r)]

    rng = np.random.default_rng(seed)
    state = [0.0, 0.0, math.radians(30.0), 0.0, 0.0]
    t0, rows = 0.0, []
    every = int(round(rate / gps_rate))
    for duration, u0, u1 in plan:
        n = int(round(duration * rate))
        ts = t0 + np.arange(n) / rate
        sol = solve_ivp(f, (t0, t0 + duration), state, args=(u0, u1), method="DOP853",
                        rtol=1e-10, atol=1e-12, dense_output=True)
        for t in ts:
            e, nn, psi, v, r = sol.sol(t)
            fix = len(rows) % every == 0
            rows.append((float(t), e + rng.normal(0, gps_sigma) if fix else None,
                         nn + rng.normal(0, gps_sigma) if fix else None,
                         (math.degrees(psi) + rng.normal(0, compass_sigma)) % 360.0, u0, u1))
        state = list(sol.sol(t0 + duration))
        t0 += duration
    return rows


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "east", "north", "heading", "thrust", "turn"])
        for r in rows:
            w.writerow(["" if v is None else repr(float(v)) for v in r])
    return path


def _close(fit, true=TRUE, tol=0.05):
    got = (fit.params.p1, fit.params.p2, fit.params.p5, fit.params.p6)
    for name, g, t in zip(("p1", "p2", "p5", "p6"), got, true):
        assert abs(g - t) <= tol * t, f"{name} = {g:.5g}, true {t:.5g}"


def test_recovers_the_parameters_of_independent_trials_within_5_percent(tmp_path):
    log = write_csv(tmp_path / "trials.csv", fly_trials())
    fit = identify(read_log(log))
    _close(fit)
    for axis in (fit.surge, fit.yaw):
        assert axis.values is not None
        for v, (lo, hi) in zip(axis.values, axis.intervals):
            assert lo < v < hi and hi - lo < 0.1 * v
        # the protocol's own stages saw the trials: one coast-down per trial
        assert len(axis.protocol["coast_downs"]) >= 3
    assert fit.yaw.residual == pytest.approx(1.5, rel=0.2)   # the compass noise, deg
    assert fit.surge.residual == pytest.approx(0.5, rel=0.3)   # the GPS noise, m


def test_the_cli_writes_a_parameter_file_simulate_uses(tmp_path, capsys):
    log = write_csv(tmp_path / "trials.csv", fly_trials(seed=3))
    params = tmp_path / "folaga.yaml"
    assert main(["identify", str(log), "-o", str(params), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["identified"] == ["p1", "p2", "p5", "p6"]
    for name, true in zip(("p1", "p2", "p5", "p6"), TRUE):
        lo, hi = doc[("surge" if name in ("p1", "p2") else "yaw")][name]["interval"]
        assert lo <= doc["params"][name] <= hi
        assert doc["params"][name] == pytest.approx(true, rel=0.05)
    p = load_params(params)
    assert p.p5 == doc["params"]["p5"]
    # simulate flies with them: the Folaga turns otherwise, and arrives elsewhere
    mission = str(ROOT / "examples" / "ty_colo.yaml")
    runs = {}
    for extra in ([], ["--params", str(params)]):
        assert main(["simulate", mission, "reach c1", "--model", "folaga", "--json",
                     *extra]) == 0
        runs[bool(extra)] = json.loads(capsys.readouterr().out)["arrivals"]
    assert runs[True]["c1"][0]["east"] != runs[False]["c1"][0]["east"]
    assert main(["simulate", mission, "reach c1", "--params", str(params)]) == 2
    assert "--params is for --model folaga" in capsys.readouterr().err


def test_a_ros1_bag_with_a_manual_takeover(tmp_path):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    F64 = store.types["std_msgs/msg/Float64"]
    Bool = store.types["std_msgs/msg/Bool"]
    Fix = store.types["sensor_msgs/msg/NavSatFix"]
    Header = store.types["std_msgs/msg/Header"]
    Status = store.types["sensor_msgs/msg/NavSatStatus"]
    Time = store.types["builtin_interfaces/msg/Time"]
    rows = fly_trials(seed=5)
    lat0, lon0, R = 48.2, -4.4, 6371008.8
    bag = tmp_path / "folaga.bag"
    with Writer(bag) as w:
        c = {k: w.add_connection(t, m.__msgtype__, typestore=store)
             for k, t, m in (("fwd", "/aww_forward", F64), ("turn", "/aww_turn", F64),
                             ("hdg", "/sensor_heading", F64), ("gps", "/sensor_gps", Fix),
                             ("manual", "/manual_control", Bool))}

        def put(key, t, msg):
            w.write(c[key], int(round((t + 5000.0) * 1e9)),
                    store.serialize_ros1(msg, msg.__msgtype__))

        put("manual", -0.5, Bool(data=False))
        last = None
        for t, e, n, h, u0, u1 in rows:
            if 300.0 <= t < 320.0:      # an operator takes over: what is sent then is not
                u0, u1, h = 0.9, 0.7, (h + 90.0) % 360.0     # the protocol's, left out
            if (u0, u1) != last:
                put("fwd", t, F64(data=u0))
                put("turn", t, F64(data=u1))
                last = (u0, u1)
            put("hdg", t + 0.001, F64(data=h))
            if e is not None:
                lat = lat0 + math.degrees(n / R)
                lon = lon0 + math.degrees(e / (R * math.cos(math.radians(lat0))))
                stamp = Time(sec=int(t + 5000), nanosec=0)
                put("gps", t + 0.002, Fix(header=Header(seq=0, stamp=stamp, frame_id="gps"),
                                          status=Status(status=0, service=1), latitude=lat,
                                          longitude=lon, altitude=0.0,
                                          position_covariance=np.zeros(9),
                                          position_covariance_type=0))
        put("manual", 300.0, Bool(data=True))
        put("manual", 320.0, Bool(data=False))
    rec = read_log(bag)
    assert len(rec.segments) == 2 and rec.segments[0][1] == pytest.approx(300.0, abs=0.1)
    _close(identify(rec))


def test_a_simulator_log_gives_the_yaw_terms(tmp_path, capsys):
    log = tmp_path / "mission.csv"
    mission = str(ROOT / "examples" / "ty_colo.yaml")
    assert main(["simulate", mission, "loop small_l 2 times", "--model", "folaga",
                 "--log", str(log)]) == 0
    capsys.readouterr()
    fit = identify(read_csv_log(log))
    # the PD law turns at varying command: the yaw terms show; the thrust never changes
    assert fit.yaw.values is not None
    # the log has the commands of every step (the PD law's, each 0.1 s) and the simulator
    # integrates as the fit does: no model error left (it was 1 to 3 % with the commands
    # sampled at the supervisor's 0.2 s and semi-implicit Euler steps)
    assert fit.params.p5 == pytest.approx(FOLAGA_PARAMS.p5, rel=0.005)
    assert fit.params.p6 == pytest.approx(FOLAGA_PARAMS.p6, rel=0.005)
    assert fit.surge.values is None and "never changes" in fit.surge.reason
    assert (fit.params.p1, fit.params.p2) == (FOLAGA_PARAMS.p1, FOLAGA_PARAMS.p2)


def test_bad_logs_are_one_line_errors(tmp_path, capsys):
    cases = {"nocols.csv": "t,east,north\n0,0,0\n",
             "back.csv": "t,thrust,turn,heading\n0,0.5,0,10\n1,0.5,0,10\n0.5,0.5,0,10\n",
             "text.csv": "t,thrust,turn,heading\n0,a,0,10\n",
             "flat.csv": "t,thrust,turn,heading\n" + "".join(f"{k},0.5,0,10\n"
                                                         for k in range(50)),
             "x.bag": "not a bag"}
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
    expected = {"nocols.csv": "nocols.csv:1: the log has no thrust, turn column",
                "back.csv": "back.csv:4: time runs backwards",
                "text.csv": "text.csv:2:", "flat.csv": "nothing to identify",
                "x.bag": "cannot read the bag"}
    for name, message in expected.items():
        assert main(["identify", str(tmp_path / name)]) == 2, name
        err = capsys.readouterr().err
        assert err.startswith("gozone: error: ") and err.count("\n") == 1
        assert message in err, err
    assert main(["identify", str(tmp_path / "missing.csv")]) == 2
    with pytest.raises(IdentificationError):
        read_log(tmp_path / "missing.bag")


def test_parameter_files(tmp_path):
    path = tmp_path / "p.yaml"
    save_params(path, FolagaParams(0.3, 0.25, 0.05, 1.5), source="trials.csv")
    assert load_params(path) == FolagaParams(0.3, 0.25, 0.05, 1.5)
    (tmp_path / "partial.yaml").write_text("params: {p5: 0.05}\ncontroller: {kp: 0.1}\n")
    pf = read_parameter_file(tmp_path / "partial.yaml")
    assert pf.params.p5 == 0.05 and pf.params.p1 == FOLAGA_PARAMS.p1
    assert pf.pd.kp == 0.1 and pf.pd.kd == 0.25
    bad = {"neg.yaml": ("model: folaga\nparams:\n  p1: 0.2\n  p2: -1\n", ":4: p2 must be > 0"),
           "key.yaml": ("params: {p1: 0.2}\ngains: 3\n", ":2: unknown key 'gains'"),
           "model.yaml": ("model: riptide\n", ":1: parameters of model 'riptide'"),
           "str.yaml": ("params:\n  p6: fast\n", ":2: p6 must be a number"),
           "yaml.yaml": ("params: [1, 2\n", "not YAML")}
    for name, (text, message) in bad.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(ParamsError, match=message.replace("[", r"\[")):
            load_params(tmp_path / name)


# --- ordinary logs: bounded stages, one line when a fit cannot be made -----------------------
def fly_model_trials(seed, gps_every=5.0, gps_sigma=1.5, compass_sigma=1.5, dt=0.1,
                     straight=40.0, coast=40.0, p=TRUE):
    """The protocol flown by the project's own model (vehicles.folaga_model.FolagaModel, steps
    of ``dt``), the GPS subsampled to one fix every ``gps_every`` s with ``gps_sigma`` of
    noise: rows (t, east, north, heading, u0, u1)."""
    from vehicles.folaga_model import FolagaModel

    model = FolagaModel(FolagaParams(*p))
    plan = []
    for u0 in (0.4, 0.7, 1.0):
        plan += [(straight, u0, 0.0), (coast, 0.0, 0.0)]
    for u1 in (0.3, 0.6, 1.0, -0.5, -1.0):
        plan += [(25.0, 0.0, u1), (25.0, 0.0, 0.0)]
    rng = np.random.default_rng(seed)
    state, rows, k = (0.0, 0.0, 30.0, 0.0, 0.0), [], 0
    every = int(round(gps_every / dt))
    for duration, u0, u1 in plan:
        for _ in range(int(round(duration / dt))):
            fix = k % every == 0
            rows.append((k * dt, state[0] + rng.normal(0, gps_sigma) if fix else None,
                         state[1] + rng.normal(0, gps_sigma) if fix else None,
                         (state[2] + rng.normal(0, compass_sigma)) % 360.0, u0, u1))
            state = model.step(state, u0, u1, dt)
            k += 1
    return rows


@pytest.mark.parametrize("straight, coast", [(40.0, 40.0), (20.0, 10.0), (10.0, 5.0)])
def test_an_ordinary_log_is_identified_or_said_not_to_be_never_an_internal_error(
        tmp_path, capsys, straight, coast):
    import warnings

    for seed in range(2):
        log = write_csv(tmp_path / f"gps02_{seed}.csv",
                        fly_model_trials(seed, straight=straight, coast=coast))
        with warnings.catch_warnings():
            warnings.simplefilter("error")          # no stray warning either
            fit = identify(read_log(log))
        for axis in (fit.surge, fit.yaw):
            if axis.values is None:
                assert axis.reason
                continue
            for v, (lo, hi), default in zip(axis.values, axis.intervals,
                                            {("p1", "p2"): (0.2, 0.2),
                                             ("p5", "p6"): (0.0609, 2.0)}[axis.names]):
                # bounded: no 1e92 from a stage that ran off with the noise
                assert default / 1e3 < v < default * 1e3 and lo <= v <= hi
                assert hi - lo <= v          # within +/- 50 %, else not identified
        code = main(["identify", str(log)])
        captured = capsys.readouterr()
        assert code in (0, 1) and "internal error" not in captured.err, captured.err
        assert code == (1 if fit.failed else 0)


def test_a_fit_that_cannot_be_made_is_not_identified_with_why(tmp_path, capsys):
    # the thrust changes but the fixes never move (a vehicle held at a quay): the surge fit
    # runs p1 to the edge of its search; the turn never changes
    rng = np.random.default_rng(7)
    rows = [(0.1 * k, rng.normal(0, 1.5) if k % 50 == 0 else None,
             rng.normal(0, 1.5) if k % 50 == 0 else None, (30 + rng.normal(0, 1.5)) % 360,
             (0.0, 0.5, 1.0)[(k // 300) % 3], 0.0) for k in range(2400)]
    log = write_csv(tmp_path / "held.csv", rows)
    assert main(["identify", str(log), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["status"] == "not_identified" and doc["identified"] == []
    assert doc["surge"]["failed"] is True and doc["yaw"]["failed"] is False
    assert main(["identify", str(log), "-o", str(tmp_path / "p.yaml")]) == 1
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    assert lines[0] == (f"{log}: not identified: surge: {doc['surge']['reason']}; yaw: the "
                        f"turn column never changes: only p_prop/p_frot shows")
    assert "no parameter file written" in lines[1] and not (tmp_path / "p.yaml").exists()
    assert captured.err == ""


def _bag(path, rows, topics):
    """A ROS1 bag of ``rows`` (t, east, north, heading, u0, u1) with only ``topics`` of the
    Folaga's (commands at each change, the compass each row, a fix where there is one)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    F64 = store.types["std_msgs/msg/Float64"]
    Fix = store.types["sensor_msgs/msg/NavSatFix"]
    Header = store.types["std_msgs/msg/Header"]
    Status = store.types["sensor_msgs/msg/NavSatStatus"]
    Time = store.types["builtin_interfaces/msg/Time"]
    kinds = {"/aww_forward": F64, "/aww_turn": F64, "/sensor_heading": F64,
             "/sensor_echosounder": F64, "/sensor_gps": Fix}
    with Writer(path) as w:
        c = {t: w.add_connection(t, kinds[t].__msgtype__, typestore=store) for t in topics}

        def put(topic, t, msg):
            if topic in c:
                w.write(c[topic], int(round((t + 5000.0) * 1e9)),
                        store.serialize_ros1(msg, msg.__msgtype__))
        last = None
        for t, e, n, h, u0, u1 in rows:
            if (u0, u1) != last:
                put("/aww_forward", t, F64(data=u0))
                put("/aww_turn", t, F64(data=u1))
                last = (u0, u1)
            put("/sensor_heading", t + 0.001, F64(data=h))
            put("/sensor_echosounder", t + 0.002, F64(data=12.0))
            if e is not None:
                put("/sensor_gps", t + 0.003, Fix(
                    header=Header(seq=0, stamp=Time(sec=int(t + 5000), nanosec=0),
                                  frame_id="gps"),
                    status=Status(status=0, service=1), latitude=48.2 + n / 111e3,
                    longitude=-4.4 + e / 74e3, altitude=0.0,
                    position_covariance=np.zeros(9), position_covariance_type=0))
    return path


def test_a_bag_without_gps_says_what_it_lacks(tmp_path, capsys):
    import warnings

    rows = fly_trials(seed=2)
    # a bag recorded under water: no /sensor_gps; the yaw still shows in the turns
    bag = _bag(tmp_path / "mission.bag", rows, ("/aww_forward", "/aww_turn", "/sensor_heading",
                                                "/sensor_echosounder"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit = identify(read_log(bag))
    assert fit.surge.values is None and not fit.surge.failed
    assert fit.surge.reason == "no /sensor_gps fixes while commanded"
    assert fit.params.p5 == pytest.approx(TRUE[2], rel=0.05)
    assert main(["identify", str(bag)]) == 0
    captured = capsys.readouterr()
    assert "surge: not identified (no /sensor_gps fixes while commanded)" in captured.out
    assert captured.err == ""
    # no compass either: nothing to identify, one line naming what is missing, exit 2
    bare = _bag(tmp_path / "bare.bag", rows, ("/aww_forward", "/aww_turn",
                                              "/sensor_echosounder"))
    assert main(["identify", str(bare)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == (
        f"gozone: error: {bare}: nothing to identify: surge: no /sensor_gps fixes while "
        f"commanded; yaw: no /sensor_heading readings while commanded\n")


def test_the_yaw_intervals_from_the_simulator_hold_the_truth_at_their_stated_rate():
    # The project's own model at dt = 0.1 s (its RK4 step is the identifier's): turns on the
    # spot and coasting, a 10 Hz compass with 1.5 deg of noise, several noise seeds. With the
    # model error gone the 95% intervals hold the true p5 and p6 about 95% of the time: at
    # least 9 of 12 (if each held with probability 0.95, fewer than 9 has odds of 0.2 %).
    from vehicles.folaga_model import FolagaModel

    model = FolagaModel(FolagaParams(*TRUE))
    held, fits = 0, []
    for seed in range(6):
        rng = np.random.default_rng(100 + seed)
        state, rows, k = (0.0, 0.0, 30.0, 0.0, 0.0), [], 0
        for u1 in (0.3, 0.6, 1.0, -0.5, -1.0):
            for duration, u in ((25.0, u1), (25.0, 0.0)):
                for _ in range(int(round(duration / 0.1))):
                    rows.append((round(0.1 * k, 6), None, None,
                                 (state[2] + rng.normal(0, 1.5)) % 360.0, 0.0, u))
                    state = model.step(state, 0.0, u, 0.1)
                    k += 1
        from vehicles.identify import Record
        a = np.array([(t, h, u) for t, _, _, h, _, u in rows])
        rec = Record(a[:, 0], np.zeros(len(a)), a[:, 2], a[:, 0], a[:, 1], np.zeros(0),
                     np.zeros(0), np.zeros(0), source="turns")
        fit = identify(rec).yaw
        for true, (lo, hi) in zip(TRUE[2:], fit.intervals):
            held += lo <= true <= hi
        fits.append(fit.values)
    assert held >= 9, (held, fits)
    # and unbiased: the mean over the seeds within 0.3 % of the truth (the intervals' width)
    mean = np.mean(np.array(fits), axis=0)
    assert abs(mean[0] / TRUE[2] - 1) < 0.003 and abs(mean[1] / TRUE[3] - 1) < 0.003, mean
