"""Small numpy models with a known truth, for the solvers' tests (not shipped in ``solvers/``).

- :mod:`models.fan`: the SURVISHNO fan rendered column by column (C1);
- :mod:`models.beam`: beam-position matrices of a swept cantilever seen through a rolling shutter (C2).
"""
