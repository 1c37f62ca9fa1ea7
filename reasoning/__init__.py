"""Go-Zone mission reasoning: mission files, their Prolog knowledge base, queries and plans.

>>> from reasoning import load_mission, Reasoner
>>> plan = Reasoner(load_mission("examples/ty_colo.yaml")).query("reach c2")   # doctest: +SKIP
>>> plan.route                                                                    # doctest: +SKIP
['a1', 'b1', 'c1', 'b2', 'c2']

Stages, one module each: :mod:`~reasoning.yamlnodes` (safe YAML with lines),
:mod:`~reasoning.loader` (validation into :mod:`~reasoning.mission`),
:mod:`~reasoning.compiler` (Prolog text), :mod:`~reasoning.engine` (janus),
:mod:`~reasoning.query` (the query language), :mod:`~reasoning.planner` (with
:mod:`~reasoning.ordering`, the heuristic order of many items) and :mod:`~reasoning.plan`.
Beside them: :mod:`~reasoning.limits` (the bounds of every number),
:mod:`~reasoning.analysis` (what ``gozone check`` warns about) and :mod:`~reasoning.cache`
(the compiled-mission cache: ``open_reasoner(path)``).
"""

from .errors import GozoneError, LimitExceeded, MissionError, NoRoute, QueryError
from .loader import load_mission, parse_mission
from .mission import Crosses, Cycle, CycleStability, Elapsed, ElapsedAs, Mission, Safety, Step, Zone
from .plan import Plan, PlanStep
from .planner import Reasoner
from .query import parse_query

__all__ = ["load_mission", "parse_mission", "Reasoner", "Plan", "PlanStep", "Mission", "Zone",
           "Cycle", "Step", "Elapsed", "ElapsedAs", "Crosses", "MissionError", "QueryError",
           "NoRoute", "GozoneError", "LimitExceeded", "parse_query", "Safety", "CycleStability"]
