"""C1: the zebra-tape reference IAS from a TTL soundtrack (numpy in, numpy out)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from harness.references import edges as _edges
from harness.references import ias as _ias
from harness.references import tape as _tape


#: A run's next edge is overdue (the rotor has halted) after this many times its last edge interval.
OVERDUE = 1.5

#: A run of fewer edges, a still gap away from any other, is noise on a still rotor's track (a rotor that moves
#: turns on for many stripes).
MIN_RUN_EDGES = 3


@dataclass
class C1Result:
    """Everything the C1 reference computation found.

    Attributes
    ----------
    t_s : ndarray
        Video frame times of the usable frames.
    ias_hz : ndarray
        Reference IAS (rev/s, unsigned) at ``t_s``.
    law : harness.references.ias.AngleLaw
        The unsigned angle law on the **audio** clock.
    geometry : harness.references.tape.Geometry
        The tape geometry (estimated on the longest run).
    edges : harness.references.edges.EdgeTrain
    runs : list of dict
        Per run: first/last edge time (audio clock), edges, revolutions, offset and reversal relative to
        the longest run.
    """

    t_s: np.ndarray
    ias_hz: np.ndarray
    law: object
    geometry: _tape.Geometry
    edges: _edges.EdgeTrain
    runs: list = field(default_factory=list)
    audio_span_s: tuple = (0.0, 0.0)


def angle_law(edge_train: _edges.EdgeTrain, n_marks: int, *, marks_model: str = "auto", interp: str = "pchip",
              still_gap_s: float = 0.25, audio_span_s: tuple[float, float] | None = None,
              knot_revs: float = 1.0) -> tuple[_ias.AngleLaw, _tape.Geometry, list[dict]]:
    """Edges -> runs -> geometry (on the longest run) -> unsigned angle law.

    Raises
    ------
    harness.references.tape.TapeMismatch
        Under two revolutions, or a marks count that does not fit the edge pattern.
    """
    runs, removed = [], 0
    for run in _tape.split_runs(edge_train.t_s, edge_train.rising, still_gap_s):
        if run.n_edges < MIN_RUN_EDGES:  # noise on a still rotor's track, not a rotation
            removed += run.n_edges
            continue
        pieces, n = _tape.repair_glitches(run, n_marks)
        runs += pieces
        removed += n
    if not runs:
        raise _tape.TapeMismatch(f"the track holds {edge_train.t_s.size} isolated edges, no rotation")
    longest = int(np.argmax([r.n_edges for r in runs]))
    geo = _tape.estimate_geometry(runs[longest], n_marks, marks_model, knot_revs=knot_revs)
    lo, hi = audio_span_s if audio_span_s is not None else (-np.inf, np.inf)
    laws, info, joins = [], [], []
    aligned = {longest: (0, False)}
    for i in sorted(range(len(runs)), key=lambda i: abs(i - longest)):  # outwards from the longest run
        if i in aligned:
            continue
        # across a dropout the rotor keeps its direction: align in the direction of the neighbour already done
        nb = i + 1 if i < longest else i - 1
        cut = runs[i].cut_end if i < longest else runs[i].cut_start
        aligned[i] = _tape.align_run(runs[i], geo, reverse=aligned[nb][1] if cut else None)
    for i, run in enumerate(runs):
        offset, reverse = aligned[i]
        u = _tape.edge_angles(run, geo, offset, reverse)
        # a run is cut by the recording (not ended by a halt) when its next edge is not yet overdue there
        first_dt = run.t_s[1] - run.t_s[0] if run.n_edges > 1 else still_gap_s
        last_dt = run.t_s[-1] - run.t_s[-2] if run.n_edges > 1 else still_gap_s
        laws.append(_ias.RunLaw(run.t_s, u, _tape.end_stripes_rev(run.n_edges, geo, offset, reverse),
                                open_start=run.cut_start or run.t_s[0] - lo < min(OVERDUE * first_dt, still_gap_s),
                                open_end=run.cut_end or hi - run.t_s[-1] < min(OVERDUE * last_dt, still_gap_s),
                                interp=interp))
        info.append({"t_first_s": float(run.t_s[0]), "t_last_s": float(run.t_s[-1]), "edges": run.n_edges,
                     "revolutions": float(u[-1]), "offset": int(offset), "reversed": bool(reverse),
                     "direction_observable": True if i == longest else _tape.direction_observable(run, geo),
                     "cut_at_dropout": [bool(run.cut_start), bool(run.cut_end)]})
    geo.extra["spurious_edges_removed"] = removed
    # across a dropout, the angle travelled comes from the tape (edges lost up to whole revolutions)
    for i in range(1, len(runs)):
        if not runs[i].cut_start:
            joins.append(None)
            continue
        prev, (p_off, p_rev), (offset, reverse) = runs[i - 1], aligned[i - 1], aligned[i]
        g_last = p_off - (prev.n_edges - 1) if p_rev else p_off + prev.n_edges - 1
        predicted = 0.5 * (laws[i - 1].v_end + laws[i].v_start) * (runs[i].t_s[0] - prev.t_s[-1])
        joins.append(_tape.dropout_travel(geo, g_last, offset, reverse, predicted))
    return _ias.AngleLaw(laws, joins), geo, info


def usable_frames(t_frames_s: np.ndarray, audio_lag_s: float, audio_span_s: tuple[float, float]) -> np.ndarray:
    """Frames whose centre, read on the audio clock (``t + lag``), lies inside the recording."""
    tau = np.asarray(t_frames_s) + audio_lag_s
    return (tau >= audio_span_s[0]) & (tau <= audio_span_s[1])


def c1_reference(samples: np.ndarray, rate_hz: float, t_frames_s: np.ndarray, f_fr_hz: float, audio_lag_s: float,
                 n_marks: int, *, t0_s: float = 0.0, marks_model: str = "auto", interp: str = "pchip",
                 still_gap_s: float = 0.25) -> C1Result:
    """The C1 reference IAS of each usable frame, from the recorded TTL.

    Parameters
    ----------
    samples : ndarray, shape (n,) or (n, channels)
        The soundtrack.
    rate_hz, t0_s : float
        Sample rate, and the time of sample 0 on the video clock.
    t_frames_s : ndarray
        Video frame times.
    f_fr_hz : float
        Frame rate (the IAS window is ``1 / f_fr_hz``).
    audio_lag_s : float
        The reference at video time t is read from audio time ``t + audio_lag_s``.
    n_marks : int
        Marks on the tape.
    marks_model : {"auto", "hybrid", "full", "odd", "none"}
        See :mod:`harness.references.tape`.
    interp : {"pchip", "cubic", "linear"}
        Interpolation of the angle between edges.
    still_gap_s : float
        An edge gap longer than this is a still rotor.

    Raises
    ------
    harness.references.edges.NoEdges, harness.references.tape.TapeMismatch
    """
    et = _edges.detect_edges(samples, rate_hz, t0_s=t0_s, frame_period_s=1.0 / f_fr_hz)
    span = (t0_s, t0_s + (len(samples) - 1) / rate_hz)
    law, geo, info = angle_law(et, n_marks, marks_model=marks_model, interp=interp, still_gap_s=still_gap_s,
                               audio_span_s=span)
    keep = usable_frames(t_frames_s, audio_lag_s, span)
    t = np.asarray(t_frames_s, dtype=float)[keep]
    return C1Result(t_s=t, ias_hz=_ias.frame_ias_hz(law, t, f_fr_hz, audio_lag_s), law=law, geometry=geo,
                    edges=et, runs=info, audio_span_s=span)
