"""The run loop: observe the vehicle, let the supervisor decide, command the vehicle.

::

    observe() --> Supervisor.step(obs) --> command(cmd) --> wait one period --> ...

The loop calls the vehicle, never the other way round. For a simulated vehicle "wait" is
``advance(period)``; for a real one it is the wall clock (the adapters in ``vehicles/`` pace
themselves). :func:`run` ends when the net reaches ``done`` or ``abort``, when a simulated
vehicle runs aground (it has a true ``grounded`` flag: status ``grounded``, the supervisor's
journal gets a ``grounded`` event saying where and when, the vehicle is told to stop), or at
``t_max``. Why it ended is :attr:`RunResult.cause`: the supervisor's ``abort_reason`` for an
abort, ``land`` for a grounding, ``t_max`` when time ran out, None when done.

After an abort, a simulated vehicle flies on (``coast=True``, what :func:`gozone_runtime.simulate.
simulate` asks): the stop holds (thrust 0), the current still acts, the vehicle ascends, and the
loop goes on observing until the vehicle is at rest at the surface (its ``at_rest()``), or
``coast_max`` s have passed. Those observations reach ``on_observation`` and the log like the
others, and a grounding then ends the run ``grounded``, as before the abort.

Resuming a simulation. A simulated world is deterministic for a given seed, so after a crash
the loop re-runs it with the commands the journal recorded (they change only at firings, whose
times the journal holds) up to the last firing, and hands over to the supervisor resumed from
the journal: the run then ends exactly as an uninterrupted one. (A real vehicle needs none of
this: the world kept going while the supervisor was down.) The replay finds each firing's
observation by the vehicle's true simulated time, when the journal's firing records hold it
(``{"vehicle": {"t": ...}}``, the supervisor's checkpoint), so a clock fault that makes the
vehicle's clock run backwards, and read the same time twice, still replays exactly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Optional

from vehicles.protocol import Command, Observation

from .journal import JournalError, read_journal
from .supervisor import Supervisor, _command_of

__all__ = ["run", "RunResult", "replay_to_last_firing"]


_STOP = Command(None, 0.0, abort=True, surface=True)


@dataclass
class RunResult:
    status: str  # done | aborted | grounded | timeout (t_max reached)
    sim_time: float
    wall_time: float
    fired: list
    events: list
    observations: int = 0
    resumed_from: Optional[int] = None  # firings already in the journal when resumed
    log: list = field(default_factory=list)  # (t, depth, heading command) per observation
    cause: Optional[str] = None  # abort_reason | "land" | "t_max" | None (done)
    grounded: Optional[dict] = None  # t, east, north, depth where a sim vehicle ran aground
    rest: Optional[dict] = None  # after an abort: t, east, north where it came to rest


def _cause(supervisor: Supervisor, status: str) -> Optional[str]:
    if status == "aborted":
        return getattr(supervisor, "abort_reason", None) or "abort"
    return {"grounded": "land", "timeout": "t_max"}.get(status)


def run(supervisor: Supervisor, vehicle, *, period: float, t_max: float,
        advance: Optional[Callable[[float], object]] = None,
        on_observation: Optional[Callable[[Observation, Command], None]] = None,
        keep_log: bool = False, pace: Optional[float] = None,
        resumed: bool = False, clock: Optional[Callable[[], float]] = None,
        coast: bool = False, coast_max: float = 300.0) -> RunResult:
    """Fly ``vehicle`` with ``supervisor`` until the mission ends or ``t_max``.

    Parameters
    ----------
    supervisor : Supervisor
    vehicle : Vehicle
        Anything with ``observe()`` and ``command(cmd)``.
    period : float
        Seconds between observations (the echosounder period).
    t_max : float
        Stop (status ``timeout``) when the run's time (``clock``) passes it.
    advance : callable, optional
        How to let ``period`` seconds pass; default ``vehicle.advance``.
    on_observation : callable, optional
        Called with each observation and the command that answered it.
    keep_log : bool
        Keep ``(t, depth, heading commanded)`` of every observation in the result.
    pace : float, optional
        Hold a simulation to this many simulated seconds per wall-clock second (to watch it,
        or to have time to interrupt it); default: as fast as it goes.
    resumed : bool
        The vehicle stands where :func:`replay_to_last_firing` left it, at the observation of
        the last firing, already commanded: the loop goes on from the next observation.
    clock : callable, optional
        The run's own time, for ``t_max``, ``pace`` and ``sim_time`` (a simulator's true time,
        which a clock fault does not move); default the observations' ``t``.
    coast : bool
        After an abort, keep flying a vehicle that has ``at_rest()`` until it is at rest (at
        most ``coast_max`` s of the run's time), so that the drift after the stop is flown
        and checked for grounding too.
    """
    wait = advance if advance is not None else vehicle.advance
    log = []
    n = 0
    wall0 = time.perf_counter()
    step = supervisor.step
    if resumed:
        if supervisor.finished:  # it had ended: nothing left to run
            status = "done" if supervisor.done else "aborted"
            return RunResult(status, supervisor.fired[-1]["t"], 0.0, list(supervisor.fired),
                             list(supervisor.events), 0, log=log,
                             cause=_cause(supervisor, status))
        wait(period)
    obs = vehicle.observe()
    now = clock if clock is not None else (lambda: obs.t)
    t0 = now()
    grounded = rest = None
    coasting = None  # the run's time the coast after an abort began
    at_rest = getattr(vehicle, "at_rest", None) if coast else None
    while True:
        if getattr(vehicle, "grounded", False):  # a simulated vehicle on land: the run is over
            grounded = dict(vehicle.grounded_at)
            supervisor.report_event(obs.t, "grounded", (
                f"ran aground at ({grounded['east']:.1f}, {grounded['north']:.1f}) m, "
                f"{grounded['t']:.1f} s into the run (depth {grounded['depth']:.2f} m: land)"
                + (" while coming to rest after the abort" if coasting is not None else "")))
            vehicle.command(_STOP)
            break
        if pace:
            ahead = (now() - t0) / pace - (time.perf_counter() - wall0)
            if ahead > 0:
                time.sleep(ahead)
        if coasting is None:
            cmd = step(obs)
            n += 1
            vehicle.command(cmd)
        # else the stop holds: the vehicle drifts and ascends, nobody commands it
        if keep_log:
            log.append((obs.t, obs.depth, cmd.heading))
        if on_observation is not None:
            on_observation(obs, cmd)
        if coasting is None and supervisor.finished:
            if at_rest is None or not supervisor.aborted:
                break
            coasting = now()
        if coasting is not None:
            if at_rest():
                rest = {"t": now(), "east": obs.east, "north": obs.north}
                break
            if now() - coasting >= coast_max:
                break
        elif now() >= t_max:
            break
        wait(period)
        obs = vehicle.observe()
    if grounded is not None:
        status = "grounded"
    else:
        status = "done" if supervisor.done else ("aborted" if supervisor.aborted else "timeout")
    return RunResult(status, now(), time.perf_counter() - wall0, list(supervisor.fired),
                     list(supervisor.events), n, log=log, cause=_cause(supervisor, status),
                     grounded=grounded, rest=rest)


def replay_to_last_firing(journal, vehicle, *, period: float,
                          on_firing: Optional[Callable[[dict, Observation], None]] = None) -> int:
    """Re-run a deterministic simulated ``vehicle`` (fresh, same seed) with the commands the
    journal recorded, up to the observation of its last firing, commanded as it was then.

    Returns the number of firings replayed; ``on_firing(record, observation)`` sees each. The
    vehicle is then in the very state it had when the supervisor last fired: go on with
    :func:`run` and ``resumed=True``.

    Raises
    ------
    JournalError
        When the simulation does not meet a recorded firing (another world than the journal's).
    """
    records, _ = read_journal(journal)
    from petri.mission_net import MissionNet
    net = MissionNet.from_dict(records[0]["net"])
    fires = [r for r in records if r.get("kind") == "fire"]
    if not fires:
        return 0
    command = _command_of(net.initial_action)
    true_time = [(r.get("vehicle") or {}).get("t") for r in fires]
    have_true = hasattr(vehicle, "t") and all(isinstance(t, (int, float)) for t in true_time)
    tol = 0.25 * period

    def due(i: int, obs: Observation) -> bool:
        if have_true:
            return abs(vehicle.t - true_time[i]) <= tol
        return fires[i]["t"] == obs.t

    def missed(i: int, obs: Observation) -> bool:
        return (vehicle.t > true_time[i] + tol) if have_true else obs.t > fires[i]["t"]

    k = 0
    obs = vehicle.observe()
    while True:
        while k < len(fires) and due(k, obs):
            command = _command_of(net.transitions[fires[k]["transition"]].action, command)
            if on_firing is not None:
                on_firing(fires[k], obs)
            k += 1
        vehicle.command(command)
        if k >= len(fires):
            break
        if missed(k, obs):
            raise JournalError(f"{journal}: the simulation does not replay the journal: no "
                               f"observation at t = {fires[k]['t']} (another world: seed, "
                               f"options or bathymetry changed?)")
        vehicle.advance(period)
        obs = vehicle.observe()
    return len(fires)
