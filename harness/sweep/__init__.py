"""Benchmark sweeps (``harness sweep``, ``docs/sweep.md``): every entrant across a grid of synthetic conditions.

- :mod:`harness.sweep.spec`: the sweep's TOML spec (base, challenges, axes, seeds, entrants) and its presets;
- :mod:`harness.sweep.cells`: the grid's cells, and one cell's work (synthesise, run, score), a pure
  function of its parameters that a Dask worker runs;
- :mod:`harness.sweep.engine`: the cells on Dask (a ``LocalCluster`` or an existing scheduler), each
  finished cell written atomically, ``--resume``;
- :mod:`harness.sweep.outputs`: ``sweep.csv`` and ``sweep.json``;
- :mod:`harness.sweep.report`: ``report.html`` (metric against each axis, heatmaps, breaking points).
"""
