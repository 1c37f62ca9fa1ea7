"""Go-Zone's runtime: the supervisor that runs mission nets, and the drivers that fly them.

>>> from gozone_runtime import Supervisor, Observation, Command

* :mod:`~gozone_runtime.supervisor` — fires the validated net on observations (TINA's rules,
  faults, clocks) and commands the heading; :mod:`~gozone_runtime.detector` — isobath crossings
  with hysteresis and confirmation; :mod:`~gozone_runtime.journal` — the append-only journal a
  restarted supervisor resumes from;
* :mod:`~gozone_runtime.loop` — the run loop between a supervisor and any vehicle;
* :mod:`~gozone_runtime.simulate` and :mod:`~gozone_runtime.replay` — a flight on the simulator,
  a replay of a recorded bag; :mod:`~gozone_runtime.plot` — the flight drawn over the bottom.

``Observation`` and ``Command`` are defined with the vehicle protocol in :mod:`vehicles` and
re-exported here. Campaigns are in :mod:`campaign`, the command line in :mod:`cli`.
"""

from vehicles.protocol import Command, Observation

from .supervisor import Supervisor

__all__ = ["Supervisor", "Observation", "Command"]
