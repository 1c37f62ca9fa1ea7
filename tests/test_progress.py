"""Feedback on long work (cli.common.Progress): a line every 10 s when piped, a redrawn status
line on a terminal, nothing for short work; driven by a clock the test holds."""

from __future__ import annotations

import io
import time

from cli.common import Progress


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_piped_one_line_every_ten_seconds_with_how_far():
    log, clock = io.StringIO(), Clock()
    p = Progress("campaign", stream=log, tty=False, clock=clock, thread=False)
    p.say("flying 1000 runs")
    drawn = []
    for k in range(1, 61):  # one minute, a tick a second
        clock.now = float(k)
        p.count(k * 10, 1000, "runs")
        drawn.append(p.tick())
    lines = log.getvalue().splitlines()
    assert sum(drawn) == len(lines) == 6  # at 10, 20, ... 60 s
    assert lines[0] == "campaign: flying 1000 runs, 100/1000 runs (10%, 90 s left) (10 s)"
    assert lines[-1].endswith("600/1000 runs (60%, 40 s left) (60 s)")


def test_short_work_prints_nothing():
    log, clock = io.StringIO(), Clock()
    with Progress("validate", stream=log, tty=False, clock=clock, thread=False) as p:
        clock.now = 9.9
        assert not p.tick()
    assert log.getvalue() == ""


def test_terminal_redraws_one_line_and_clears_it():
    log, clock = io.StringIO(), Clock()
    with Progress("discover", stream=log, tty=True, clock=clock, thread=False) as p:
        p.say("searching")
        for k in range(1, 4):
            clock.now = float(k)
            assert p.tick()
    text = log.getvalue()
    assert text.count("\r\033[K") == 4 and "\n" not in text  # three draws and the clearing
    assert "discover: searching (3 s)" in text


def test_the_thread_draws_on_its_own():
    """Real time, with a 0.3 s period: at least two lines in 1.5 s (a busy machine may draw
    late, never early)."""
    log = io.StringIO()
    with Progress("certify", stream=log, tty=False, every=0.3) as p:
        p.say("proving cycle nw")
        time.sleep(1.5)
    lines = log.getvalue().splitlines()
    assert len(lines) >= 2 and all(s.startswith("certify: proving cycle nw (") for s in lines)


def test_quiet_under_json():
    log, clock = io.StringIO(), Clock()
    p = Progress("discover", stream=log, tty=False, clock=clock, thread=False, quiet=True)
    clock.now = 60.0
    assert not p.tick() and log.getvalue() == ""
