"""Campaigns: one mission flown many times under drawn conditions, here or on a Dask cluster.

* :mod:`campaign.flights` — the ranges (:class:`~campaign.flights.CampaignSpec`), one run
  (:func:`~campaign.flights.fly`), the summary with its Wilson interval, the rows as CSV;
* :mod:`campaign.executor` — the executor: a local Dask cluster of ``--workers K`` processes, or
  ``--scheduler tcp://HOST:PORT``, probed before use;
* :mod:`campaign.plot` — the campaign's picture.

On the top floor beside :mod:`cli`: it flies through :mod:`gozone_runtime.simulate`.
"""
