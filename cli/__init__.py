"""The ``gozone`` command line, on the top floor (DESIGN section 8).

* :mod:`cli.main` — the parser and :func:`cli.main.main`, the console script;
* :mod:`cli.mission` — check, compile, query, net, validate;
* :mod:`cli.flight` — simulate, run, replay, watchdog;
* :mod:`cli.survey` — discover, certify;
* :mod:`cli.campaign` — campaign, identify;
* :mod:`cli.common` — exit codes, :class:`~cli.common.UsageError`, argument types, output;
  :mod:`cli.loading` — the mission, plan, validated net and bathymetry the families load alike.

Each family imports only :mod:`cli.common` and :mod:`cli.loading` of this package; only
:mod:`cli.main` imports the families. ``python -m cli`` is the ``gozone`` command.
"""
