"""``gateway reprocess``: a fleet's recordings replayed ashore on Ray, one task per continuous span.

- :mod:`~gateway.fleet.plan` pure planning, no Ray: the recordings found, grouped by vessel and
  cut into continuous spans (a gap longer than the estimators' memory ends one);
- :mod:`~gateway.fleet.tasks` one span through :func:`gateway.replay.replay` (the very code of
  ``gateway replay``), as a Ray task with retries, and the resumable run with its manifest;
- :mod:`~gateway.fleet.table` the fleet table in Parquet: a row per estimate, and the spans;
- :mod:`~gateway.fleet.progress` the progress line on a terminal and the summary.

Ray and pyarrow are the optional extra ``fleet`` (``pip install 'ship-sensor-gateway[fleet]'``);
nothing here imports them at module level but :mod:`~gateway.fleet.tasks` and
:mod:`~gateway.fleet.table`, and the daemon imports nothing of this package (``.importlinter``).
"""

#: The one line a missing Ray or pyarrow is reported with.
MISSING_EXTRA = ("gateway reprocess needs Ray and pyarrow: "
                 "pip install 'ship-sensor-gateway[fleet]'")
