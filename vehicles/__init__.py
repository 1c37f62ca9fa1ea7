"""Go-Zone vehicles: one protocol, the simulator, the Folaga model and the on-board adapters.

=====================  ========================================================================
module                 what
=====================  ========================================================================
``protocol``           :class:`~vehicles.protocol.Observation`, :class:`~vehicles.protocol.Command`
                       and the ``Vehicle`` protocol (``observe()``, ``command(cmd)``)
``sim``                the kinematic simulator: unicycle with a turn-rate limit, current,
                       echosounder noise, dropouts and spikes, over a :mod:`bathymetry` grid
``faults``             ``--fault KIND@T...``: the faults a simulated flight injects
``folaga_model``       the Folaga's dynamic model (the report's equation 3.6), heading EKF and
                       PD controller, and its parameter files
``identify``           fitting that model's parameters to a CSV log or a ROS1 bag
``folaga``             the Folaga over ROS1 (rospy): the adapter and its topics
``folaga_watchdog``    the Folaga's dead-man node (``gozone watchdog``)
``riptide``            the Riptide over MOOS: the bridge, its keepalive and safety rules
``moos``               the MOOSDB as the bridge reaches it: variables, pymoos and the
                       ``uXMS``/``uPokeDB`` tools
=====================  ========================================================================

No vehicle imports the runtime: :mod:`gozone_runtime`'s loop calls the vehicle.
"""
