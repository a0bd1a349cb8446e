"""Running filters in NumPy: a moving mean along any axis and a running median, as SciPy's.

They stand in for :func:`scipy.ndimage.uniform_filter1d` and :func:`scipy.ndimage.median_filter`
in the baselines, which import no SciPy (``docs/adding-a-solver.md``): window ``i`` starts
``width // 2`` samples before ``i`` (SciPy's layout for any width, odd or even), and the ends are
padded as SciPy's ``mode`` says.
"""

from __future__ import annotations

import numpy as np

__all__ = ["median_few", "moving_mean", "running_median"]

#: SciPy's boundary modes as :func:`numpy.pad`'s: ``nearest`` holds the end value (``a a | a b c``),
#: ``reflect`` mirrors the edge sample in (``b a | a b c``), ``constant`` pads with zeros.
_PAD_MODES = {"nearest": "edge", "reflect": "symmetric", "constant": "constant"}


def _padded(y: np.ndarray, width: int, mode: str) -> np.ndarray:
    """``y`` padded on its last axis for windows of ``width`` (``width // 2`` before, the rest after)."""
    if mode not in _PAD_MODES:
        raise ValueError(f"mode {mode!r}: want one of {', '.join(_PAD_MODES)}")
    pad = [(0, 0)] * (y.ndim - 1) + [(width // 2, width - 1 - width // 2)]
    return np.pad(y, pad, mode=_PAD_MODES[mode])


def moving_mean(y: np.ndarray, width: int, axis: int = -1, mode: str = "constant") -> np.ndarray:
    """Mean over ``width`` samples along ``axis``: :func:`scipy.ndimage.uniform_filter1d` to rounding.

    Sums in float64 (a running sum's differences); the result in ``y``'s floating dtype (float64 for
    integers). ``mode``: ``"constant"`` (zeros), ``"nearest"`` or ``"reflect"``, as SciPy's.
    """
    y = np.asarray(y)
    padded = _padded(np.moveaxis(y, axis, -1), width, mode)
    c = np.zeros(padded.shape[:-1] + (padded.shape[-1] + 1,))
    np.cumsum(padded, axis=-1, dtype=np.float64, out=c[..., 1:])
    out = (c[..., width:] - c[..., :-width]) / width
    dtype = y.dtype if np.issubdtype(y.dtype, np.floating) else np.float64
    return np.moveaxis(out.astype(dtype, copy=False), -1, axis)


def running_median(x: np.ndarray, width: int, mode: str = "nearest") -> np.ndarray:
    """Running median of a 1-D ``x`` over ``width`` samples: :func:`scipy.ndimage.median_filter` to the last bit.

    On finite values: for an even ``width`` the upper of the two middle values (rank ``width // 2``), not
    their mean, as SciPy's. A NaN makes each window that holds it NaN
    (:func:`solvers.lib.c1_core.running_nanmedian` ignores them).
    """
    windows = np.lib.stride_tricks.sliding_window_view(_padded(np.asarray(x, float), width, mode), width)
    return np.partition(windows, width // 2, axis=1)[:, width // 2]


def median_few(values) -> float:
    """The median of a few Python numbers: :func:`numpy.median`'s value, without its per-call cost.

    For the per-frame loops (a handful to a few dozen values): ``np.median`` converts the list and
    partitions it, which costs tens of microseconds and releases the GIL, so that under a decoding
    thread each call may wait for it; a sort of a short list costs a microsecond. For an even count
    the mean of the two middle values, as ``np.median``.
    """
    v = sorted(values)
    n = len(v)
    if n == 0:
        raise ValueError("median of no values")
    return float(v[n // 2]) if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])
