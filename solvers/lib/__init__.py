"""The solver library: the building blocks of the baselines, importable by every solver.

One module per concern (``docs/adding-a-solver.md`` lists what a team may import):

- :mod:`solvers.lib.c1_core`: pure numpy on images and rings: thresholds, ring sampling, the
  largest inscribed circle (paper Sec. 3.2.3), blade/hole counts, sub-pixel ring edges and the
  single-frame lattice fit (Sec. 3.4), singular-feature tracking (Sec. 3.3.1), smoothing splines;
- :mod:`solvers.lib.c1_track`: reading a C1 video once: locating and calibrating the rotor on
  the still frames, streaming the per-frame measurements (:class:`~solvers.lib.c1_track.Track`);
- :mod:`solvers.lib.c1_motion`: a hand-held camera: the rotation centre's offset within each frame
  (hub rim and blade tips) and the roll from a static background, per column time;
- :mod:`solvers.lib.c1_speed`: from a track to speeds: scan direction, ``f_sh``, wagon-wheel
  unfolding, IAS per frame (Sec. 3.3-3.4);
- :mod:`solvers.lib.c1_pipeline`: what the C1 baselines share: :func:`~solvers.lib.c1_pipeline.analyse`
  and :func:`~solvers.lib.c1_pipeline.write_outputs` (``C1.csv``, ``C1_centre.csv``, ``C1.json``);
- :mod:`solvers.lib.c1_sigma`: how sure a C1 baseline is: ``ias_sigma_hz`` per frame, ``f_sh_sigma_hz``,
  its expected E and the E > 2 % flag, from its own residuals (:class:`~solvers.lib.c1_sigma.Confidence`);
- :mod:`solvers.lib.c1_stain`: a first attempt's tools: rings sampled with OpenCV, the rotor from the
  still start, the stain (M2) followed frame to frame (Sec. 3.3.1); the demo teams use it;
- :mod:`solvers.lib.c2_core`: the C2 unfolding on beam-position matrices (Sec. 4.2);
- :mod:`solvers.lib.c2_sigma`: ``modes_sigma_hz``, each mode's uncertainty from the frequency track and the fit.

Every name without a leading underscore is public: documented, tested, and kept
working across versions of the harness. Inside the sandbox this package is mounted
read-only for baselines and code submissions alike, at ``/opt/harness/solvers/lib``.
"""
