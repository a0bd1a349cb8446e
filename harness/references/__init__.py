"""Reference signals computed from a contest video's soundtrack (``docs/references.md``).

- :mod:`~harness.references.edges`: TTL edges with sub-sample times;
- :mod:`~harness.references.tape`: the zebra tape's geometry (odd mark, mark widths) from the edges;
- :mod:`~harness.references.ias`: angle law and frame IAS, with the audio lag;
- :mod:`~harness.references.c1`: the C1 pipeline; :mod:`~harness.references.shaker`: C2;
- :mod:`~harness.references.lag`: the audio lag that minimises solvers' E;
- :mod:`~harness.references.outputs`: audio loading, files and figures;
- :mod:`~harness.references.compute`: which references to compute, from which file, with which lag.
"""

#: The folder ``harness references`` writes (one file form) and ``harness score`` reads by default.
DEFAULT_FOLDER = "references"

# The choices the command line offers, here rather than in the modules that use them (which import scipy), so
# that building the parser of ``harness`` imports no scipy.

#: C1: angle interpolations between edges (:mod:`~harness.references.ias`).
INTERPOLATIONS = ("pchip", "cubic", "linear")

#: C1: which tape-geometry errors are corrected (:mod:`~harness.references.tape`).
MARKS_MODELS = ("auto", "hybrid", "full", "odd", "none")
