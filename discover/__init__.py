"""Discovery: from a bathymetry to stable cycles, their certificates and a mission (DESIGN 10).

=====================  ========================================================================
module                 what
=====================  ========================================================================
``lapmap``             an isobath as segments, rays cast for many starts at once, the lap map
``cycles``             fixed points of the lap map, lap factor, capture radius and arcs
``bruteforce``         the report's brute force (binarised map, lines by multiplication): the
                       reference the lap map is tested and benchmarked against
``scale``              the survey's cell and extent, and every default length they give
``search``             heading lists on a lattice, several isobaths, the report's filters,
                       a record of each cycle a filter drops
``coverage``           footprints, greedy + swap set cover, the covered fraction
``transitions``        open-loop legs into the next cycle's capture region (shooting in the
                       kinematic simulator)
``mission_writer``     the format-1 mission with ``bathymetry:`` and ``stability:``
``plot``               the discovery plot
``synthetic``          synthetic lakes for tests, benchmarks and the bundled survey
``certify``            interval certificates of the lap map's contraction (``gozone certify``),
                       on ``lap_model`` (the cycle and its lap map in floats),
                       ``lap_intervals`` (the lap map in codac's intervals) and ``intervals``
                       (the bottom as an interval function)
=====================  ========================================================================

It reads the seabed through :mod:`bathymetry` and flies nothing itself: ``gozone discover``
(:mod:`cli.survey`) runs them in that order and flies
every chosen cycle in the project's simulator before writing the mission.
"""
