"""The numerical core of the C2 solver (paper, Sec. 4.2, step 2 and 3), on beam-position matrices.

Everything here is pure numpy on a position matrix ``w[k, j]``: beam
column ``k`` (image column ``x[k]``), frame ``j``, DC removed. Nothing here
reads a video; :mod:`solvers.c2_unfold` builds the matrices from one.

Notation (``docs/conventions.md``)
    Column ``x`` of frame ``j`` is exposed at ``t_ij = t_j + i/f_sh`` with
    ``i`` its scan index and ``t_j`` the frame's time (``j/f_fr`` on a
    regular video; a phone's wander, :class:`View` ``t_s``). In frames, column ``x`` lags the frame time by
    the *delay* ``d(x) = i(x) * f_fr / f_sh`` (0 <= d < 1 since
    ``f_sh >= f_fr * N_C``). The *readout fraction* ``c = f_fr * N_C / f_sh``
    (0.923 on the SURVISHNO phone) parameterises ``f_sh``.

Method (paper Sec. 4.2, with what is added here)
    1. :func:`analytic` -- envelope ``A`` and unwrapped phase ``phi`` per
       column (Hilbert transform along the frames).
    2. :func:`unfold` -- ``phi_SN = S phi + 2 pi N j``; amplitude and phase
       interpolated (linearly in time, between frames ``j-1`` and ``j``) to
       the common time ``t_1j = j / f_fr``. Interpolating the unwrapped
       phase linearly is the paper's ``phi_SN - 2 pi f_SN i / f_sh`` with
       ``f_SN`` the mean unfolded frequency over the frame interval.
    3. :func:`coherence` -- ``alpha_j`` and the power ratio ``rho_j`` in
       closed form: with ``z_i = A~_i e^{i phi~_i}``, ``sum_i (Re(z_i
       e^{i alpha}))^2 = (sum |z|^2 + Re(e^{2i alpha} sum z^2)) / 2``, so
       ``rho_j = (1 + |sum z^2| / sum |z|^2) / 2`` and ``alpha_j = -arg(sum
       z^2) / 2 (mod pi)`` -- exact, no grid over ``alpha``. Beyond the
       paper (``rigid=True``, the default): each frame's column mean of ``z``
       is removed first, which makes ``rho`` blind to a rigid translation
       of the beam (the shaker's base motion) while a real ODS stays real.
    4. :func:`score` -- the paper sums ``rho_j`` over the frames; here the
       mean is weighted by the frame's energy ``sum_i |z_i|^2``, and frames
       whose aliased frequency is within 0.4 Hz of 0 or ``f_fr / 2`` get no
       weight (:class:`View` ``gate``; beyond the paper: still frames -- the
       apparent stillness at ``f = 2 f_fr`` -- carry the Hilbert phase of a
       still snake and biased ``f_sh``).
    5. :func:`search` -- scan direction, ``S``, ``N`` and ``c`` (coarse to
       fine); the best ``(direction, c)`` is shared by the views (one
       camera), the ``{S, N}`` is per view; ``c`` is then refined by a
       bounded scalar search (:func:`refine_readout`). The search scores in
       float32 on angles reduced modulo 2 pi (:meth:`View.score`, 20 times
       faster than complex float64 exponentials), the ``{S, N}`` table on
       about ``TABLE_FRAMES`` frames, the readout grid coarse to fine
       (:func:`_grid_max`).
    6. :func:`instantaneous_frequency` -- the paper's ``f_j``, averaged over
       the columns with ``A~^2`` weights (the nodal zone gets no weight);
       :func:`rigid_envelope_frequency` -- the same, and the space-averaged
       envelope, on the ODS with the rigid motion removed (what the solver
       uses).
    7. :func:`mode_frequency` -- the frame of maximal space-averaged
       envelope, smoothed; see its docstring for what is beyond the paper.
    8. :func:`fit_resonance` (beyond the paper) -- during a sweep the
       envelope peaks *after* the drive crossed the resonance (a lightly
       damped mode needs ``1 / (zeta omega0)`` seconds to build up), which
       biases step 7 by about 0.1 Hz at the SURVISHNO sweep rate. The fit
       uses the fact that a linear oscillator's complex response ``m = r
       e^{i psi}`` to a constant-amplitude sine satisfies ``|m'' + 2 zeta
       omega0 m' + omega0^2 m| = const``, i.e. ``|omega0^2 r + 2 zeta omega0
       (r' + i r psi') + r'' - r psi'^2 + i (2 r' psi' + r psi'')| = F``,
       with ``r`` the envelope and ``psi' = 2 pi f_j`` the unfolded
       frequency (derivatives by Savitzky-Golay filters): ``omega0``,
       ``zeta`` and ``F`` are fitted by least squares over the frames around
       the envelope peak (Levenberg-Marquardt with the exact Jacobian, :mod:`solvers.lib.optim`).
    9. Irregular frame times (beyond the paper): the interpolation, ``f_j`` and the resonance fit use the
       real ``t_j``, and the analytic signal is corrected for them once ``{S, N}`` is chosen
       (:meth:`View.corrected`).
"""

from __future__ import annotations

import copy
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from harness.conventions import SCAN_DIRECTIONS, scan_index_of
from harness.io.threads import pool_size
from solvers.lib.filters import moving_mean
from solvers.lib.optim import levenberg_marquardt, minimize_bounded
from solvers.lib.savgol import savgol_derivatives

TWO_PI = 2.0 * np.pi

#: Frames (about) scored per candidate in the ``{S, N}`` table of :func:`search` (every k-th frame that counts).
TABLE_FRAMES = 300

#: Readout fractions ``c = f_fr N_C / f_sh`` searched from C2 alone: ``f_sh`` from ``f_fr N_C`` (its lower bound)
#: to ``f_fr N_C / 0.85``.
C_MIN, C_MAX = 0.85, 1.0

#: Readout fractions a phone may have (a sensor reading out in half to all of the frame period): the range
#: within which another interpretation is looked for (:func:`rival`), and which a prior from the same phone's
#: C1 video (:func:`prior_readouts`) is clipped to.
PHONE_C_MIN, PHONE_C_MAX = 0.5, 1.0

#: Half-width of the readout prior around a known readout (relative): five times the C1 baselines' worst
#: ``f_sh`` error on the variant contests; the nearest other ``{S, N}`` lies 10 % or more away.
PRIOR_HALF_WIDTH = 0.05

#: Grid points of that prior; grid step of the phone's range in :func:`rival`, and the frames (about) it scores
#: each interpretation on before refining the best.
PRIOR_POINTS, RIVAL_STEP, RIVAL_FRAMES = 9, 0.025, 100

#: Frame-time offsets (s) from the regular grid below which the frame times count as regular (nothing corrected).
REGULAR_S = 1e-7

#: Frames of the local least-squares phase fit of the jitter correction (:meth:`View.corrected`; odd, centred:
#: 0.23 s at 30 fps, 0.12 s at 60 fps).
JITTER_FIT_FRAMES = 7

#: The jitter correction's unfolded frequency per frame is smoothed over this (s) (:meth:`View.corrected`).
JITTER_SMOOTH_S = 0.5

#: On irregular frame times the search's ``{S, N}`` table is scored again, on the corrected views, for this many
#: of its best ``{S, N}`` per view and direction (the raw frames' phase misleads it beyond ~1 ms at 60 fps).
JITTER_RESCORE = 3

#: Passes of that fit: the first on the raw frames' phase step (noisy), each next on the previous one's (the
#: phase error shrinks ~10-20x a pass: 125 Hz at 60 fps, 1 ms: 0.53, 0.024, 0.001 rad RMS).
JITTER_PASSES = 3

#: On irregular frame times, the gate (:class:`View`) reads the aliased frequency's mean and spread over this (s).
GATE_SMOOTH_S = 0.5


def analytic(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Envelope and unwrapped phase of each column's aliased motion (Hilbert transform along frames).

    Parameters
    ----------
    w : ndarray, shape (n_columns, n_frames)
        Beam positions, DC removed.

    Returns
    -------
    A, phi : ndarray, shape (n_columns, n_frames)
        Instantaneous envelope and unwrapped phase (rad).
    """
    z = _hilbert_rows(np.asarray(w, dtype=float))
    # unwrapped phase: the cumulative sum of the phase steps arg(z_j conj(z_{j-1})), each in (-pi, pi] -- what
    # np.unwrap gives, in one complex product instead of its several passes
    phi = np.empty(z.shape)
    phi[:, 0] = np.angle(z[:, 0])
    phi[:, 1:] = np.angle(z[:, 1:] * np.conj(z[:, :-1]))
    return np.abs(z), np.cumsum(phi, axis=1, out=phi)


def _hilbert_rows(x: np.ndarray) -> np.ndarray:
    """``scipy.signal.hilbert(x, axis=1)`` from a real FFT (half the forward transform's work).

    Float32 ``x`` gives complex64 (twice as fast), anything else complex128.
    """
    n = x.shape[1]
    X = np.fft.rfft(x, axis=1)
    h = np.full(X.shape[1], 2.0, dtype=X.real.dtype)
    h[0] = 1.0
    if n % 2 == 0:
        h[-1] = 1.0
    Z = np.zeros(x.shape, X.dtype)
    np.multiply(X, h, out=Z[:, :X.shape[1]])
    return np.fft.ifft(Z, axis=1)


def delays_frames(x: np.ndarray, n_columns: int, direction: str, readout: float) -> np.ndarray:
    """Delay of image columns ``x`` after the frame time, in frames: ``i(x) * readout / n_columns``.

    ``readout = f_fr * n_columns / f_sh``, so this is ``i(x) * f_fr / f_sh``. ``x`` may be fractional
    (the centre of a bin of columns); ``i(x)`` is :func:`harness.conventions.scan_index_of`.
    """
    return scan_index_of(np.asarray(x, dtype=float), n_columns, direction) * (readout / n_columns)


def unfold(A: np.ndarray, phi: np.ndarray, S: int, N: int, delay: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unfolded envelope and phase interpolated to the common times ``t_1j`` (paper steps (a), (b)).

    Parameters
    ----------
    A, phi : ndarray, shape (n_columns, n_frames)
        From :func:`analytic`.
    S : {-1, 1}
        Sign of the aliased frequency in ``f = S f_alias + N f_fr``.
    N : int
        Number of frame rates folded.
    delay : ndarray, shape (n_columns,) or (n_columns, n_frames - 1)
        Each column's delay after the frame time, in frames (:func:`delays_frames`), in [0, 1); per frame
        interval on irregular frame times: ``tau_i / (t_j - t_{j-1})`` (:attr:`View.gain`).

    Returns
    -------
    At, pt : ndarray, shape (n_columns, n_frames - 1)
        ``A~`` and ``phi~_SN`` at ``t_1j`` for ``j = 1 .. n_frames - 1``
        (column ``k`` at ``t_1j`` lies between its samples ``j - 1`` and ``j``).
    """
    d = np.asarray(delay, dtype=float)
    d = d[:, None] if d.ndim == 1 else d
    p = S * phi + (TWO_PI * N) * np.arange(phi.shape[1])
    pt = p[:, 1:] - d * (p[:, 1:] - p[:, :-1])
    At = A[:, 1:] - d * (A[:, 1:] - A[:, :-1])
    return At, pt


def _mod_2pi(phase: np.ndarray) -> np.ndarray:
    """``phase`` reduced to [0, 2 pi] (float64): ``np.mod`` to rounding, without its slow floating remainder."""
    return phase - TWO_PI * np.floor(phase * (1.0 / TWO_PI))


def phasor(phase: np.ndarray) -> np.ndarray:
    """``exp(i phase)`` as complex64, via float32 ``cos`` and ``sin`` of the phase reduced modulo 2 pi in float64.

    Unwrapped phases reach thousands of radians: reducing first keeps float32 exact to ~1e-6 rad.
    """
    p = _mod_2pi(phase).astype(np.float32)
    out = np.empty(p.shape, np.complex64)
    np.cos(p, out=out.real)
    np.sin(p, out=out.imag)
    return out


def coherence(At: np.ndarray, pt: np.ndarray, rigid: bool = True, energy: bool = False):
    """Power ratio ``rho_j`` and phase ``alpha_j`` of each frame's ODS (paper steps (c), (d)), in closed form.

    With ``z_i = A~_i e^{i phi~_i}``: ``rho_j = (1 + |sum_i z_i^2| / sum_i |z_i|^2) / 2``.

    Parameters
    ----------
    At, pt : ndarray, shape (n_columns, n_frames)
        From :func:`unfold`.
    rigid : bool
        True (beyond the paper): remove each frame's column mean of ``z`` first, which makes ``rho``
        blind to a rigid translation of the whole beam (the shaker's base motion, in phase with the
        drive, not with the mode) while a real ODS stays real. False: the paper's ``rho``.
    energy : bool
        Also return ``sum_i |z_i|^2`` per frame.

    Returns
    -------
    rho : ndarray, shape (n_frames,)
        In [0.5, 1]: 1 when all columns are in phase mod pi; 0.5 for a still frame.
    alpha : ndarray, shape (n_frames,)
        In [0, pi): the phase maximising ``sum_i (Re(z_i e^{i alpha}))^2``.
    e : ndarray, shape (n_frames,)
        Only with ``energy``.
    """
    z = At.astype(np.float32) * phasor(pt)
    if rigid:
        z -= z.mean(axis=0)
    z2 = (z * z).sum(axis=0, dtype=np.complex128)
    e = (z.real * z.real + z.imag * z.imag).sum(axis=0, dtype=np.float64)
    rho = 0.5 * (1.0 + np.abs(z2) / np.where(e > 0, e, 1.0))
    rho[e <= 0] = 0.5
    alpha = np.mod(-0.5 * np.angle(z2), np.pi)
    return (rho, alpha, e) if energy else (rho, alpha)


def score(rho: np.ndarray, energy: np.ndarray) -> float:
    """Energy-weighted mean of ``rho_j`` (the frames where the beam moves count most)."""
    total = float(energy.sum())
    return float((rho * energy).sum() / total) if total > 0 else 0.5


@dataclass
class View:
    """One view of the beam (direct or shadow): its position matrix, where its columns are, when its frames are.

    Attributes
    ----------
    name : str
    w : ndarray, shape (n_columns, n_frames)
        Positions (px), DC removed.
    x : ndarray, shape (n_columns,)
        Image column of each row of ``w`` (fractional for a bin of columns: its centre).
    n_image_columns : int
        Width ``N_C`` of the image.
    f_fr_hz : float
        Frame rate (nominal: the readout fraction ``c = f_fr N_C / f_sh`` is counted with it).
    min_alias_hz : float
        Frames whose aliased frequency (column-averaged) is within this of 0 or of ``f_fr / 2`` carry
        no weight in the scores (beyond the paper): there the Hilbert phase is that of a still
        (or Nyquist-folded) snake, not of the motion -- at the SURVISHNO start (``f = 2 f_fr``) it
        biased ``f_sh`` by +0.6 %.
    t_s : ndarray, shape (n_frames,), optional
        Frame times ``t_j`` (s, increasing); default ``j / f_fr``. A phone's wander around a regular
        grid (:func:`frame_grid`): column ``i`` of frame ``j`` is exposed at ``t_j + i / f_sh``.

    Derived: ``period_s`` (the grid's period), ``offset_s`` (``t_j`` minus the grid), ``gain``
    (``1 / (f_fr (t_j - t_{j-1}))``, ``j >= 1``: a column's delay in frames is ``i f_fr / f_sh`` times it),
    ``regular`` (offsets below 0.1 us: nothing to correct); ``jitter_phase_rms_rad`` (None but on a view
    returned by :meth:`corrected` for irregular frame times).
    """

    name: str
    w: np.ndarray
    x: np.ndarray
    n_image_columns: int
    f_fr_hz: float = 30.0
    min_alias_hz: float = 0.4
    t_s: np.ndarray | None = None
    A: np.ndarray = field(init=False, repr=False)
    phi: np.ndarray = field(init=False, repr=False)
    gate: np.ndarray = field(init=False, repr=False)
    jitter_phase_rms_rad: float | None = field(default=None, init=False, repr=False)

    def __post_init__(self):
        n = self.w.shape[1]
        self.t_s = (np.arange(n) / self.f_fr_hz if self.t_s is None else np.asarray(self.t_s, dtype=float))
        if self.t_s.shape != (n,) or not np.all(np.diff(self.t_s) > 0):
            raise ValueError(f"t_s must be {n} increasing frame times")
        self.period_s, self.offset_s = frame_grid(self.t_s)
        self.regular = bool(np.abs(self.offset_s).max(initial=0.0) < REGULAR_S)
        if self.regular:
            self.period_s = 1.0 / self.f_fr_hz
        self.gain = 1.0 / (self.f_fr_hz * np.diff(self.t_s))
        if np.abs(self.gain - 1.0).max(initial=0.0) < 1e-9:
            self.gain = np.ones(n - 1)
        self._set_analytic(*analytic(self.w))

    def _set_analytic(self, A: np.ndarray, phi: np.ndarray, phi_seq: np.ndarray | None = None) -> None:
        """Envelope and phase; the gate from ``phi_seq`` (the phase of the frame sequence, default ``phi``)."""
        self.A, self.phi = A, phi
        phi_seq = phi if phi_seq is None else phi_seq
        a2 = self.A[:, 1:] ** 2
        tot = a2.sum(axis=0)
        # column-averaged phase step per frame (rad): the aliased frequency is its rate on the frame grid
        self._step = (a2 * np.diff(phi_seq, axis=1)).sum(axis=0) / np.where(tot > 0, tot, 1)
        lo = hi = np.abs(self._step) / (TWO_PI * self.period_s)
        if not self.regular:  # jittered frames: a noisy step per frame, and the aliased frequency changes slowly:
            # its mean over GATE_SMOOTH_S, +- its spread there, must clear 0 and f_fr / 2
            n = round(GATE_SMOOTH_S / self.period_s)
            mean = smooth(self._step, n)
            spread = np.sqrt(np.clip(smooth(self._step ** 2, n) - mean ** 2, 0, None))
            lo, hi = ((np.abs(mean) + k * spread) / (TWO_PI * self.period_s) for k in (-1, 1))
        f_half = 0.5 / self.period_s
        self.gate = ((lo >= self.min_alias_hz) & (hi <= f_half - self.min_alias_hz))
        if not self.gate.any():  # nothing moves clearly: let every frame count rather than none
            self.gate[:] = True
        # the search's fast path keeps only the frames that count (in the gate, energy above 1e-4 of the peak)
        self._frames = np.flatnonzero(self.gate & (tot >= 1e-4 * tot.max())) + 1
        self._fast_cache: dict = {}
        self._corrected: dict = {}

    def corrected(self, S: int, N: int) -> View:
        """This view with the analytic signal of irregularly timed frames made consistent with their times (beyond the paper).

        A sinusoid of frequency ``f`` sampled at ``t_j = t0 + j T + e_j`` has, in the sequence, the phase
        ``2 pi f (t0 + j T) + 2 pi f e_j``; ``f = S f_alias + N / T`` folds the first term, not the second
        (white, broadband), of which the Hilbert transform along the frames keeps only about half. With
        ``beta_j = S 2 pi f_j e_j`` (``f_j`` the unfolded frequency of candidate ``{S, N}``, column-averaged,
        smoothed over :data:`JITTER_SMOOTH_S`) and ``Psi_j`` the grid phase (the cumulative aliased step of
        ``f_j``), each column's ``w_j = Re(c_j e^{i (Psi_j + beta_j)})`` is fitted for a slowly varying complex
        ``c`` by least squares over :data:`JITTER_FIT_FRAMES` frames (:func:`_local_phase_fit`: exact in
        ``beta``, whatever its size). The view returned has ``A = |c|``, ``phi = arg(c e^{i Psi}) + beta``:
        unfolded with ``{S, N}``, the phase of each column at its real exposure times ``t_j + i / f_sh``; its
        ``jitter_phase_rms_rad`` is the RMS of ``beta``. Only meaningful for that ``{S, N}``; ``self`` on a regular video.
        """
        if self.regular:
            return self
        key = (int(S), int(N))
        if key not in self._corrected:
            v, w = copy.copy(self), np.asarray(self.w, dtype=float)
            for _ in range(JITTER_PASSES):  # the step of the frames as they are, then the corrected one's
                f = (S * v._step / TWO_PI + N) / self.period_s  # unfolded frequency (Hz) per frame interval
                f = smooth(np.concatenate([f[:1], f]), round(JITTER_SMOOTH_S / self.period_s))
                beta = (S * TWO_PI) * f * self.offset_s
                A, phi_seq = _local_phase_fit(w, S * TWO_PI * (f * self.period_s - N), beta, JITTER_FIT_FRAMES)
                v._set_analytic(A, phi_seq + beta, phi_seq=phi_seq)
            v.jitter_phase_rms_rad = float(np.sqrt(np.mean(beta ** 2)))
            self._corrected[key] = v
        return self._corrected[key]

    def _fast(self, rows, frame_step: int = 1) -> tuple[np.ndarray, ...]:
        """Float32 arrays of the fast path for ``rows``: ``A_j``, ``g_j (A_j - A_{j-1})``, ``phi_j mod 2 pi``,
        ``g_j (phi_j - phi_{j-1})``, ``g_j`` (every ``frame_step``-th frame that counts; ``g`` = :attr:`gain`)."""
        key = ("all" if isinstance(rows, slice) else np.asarray(rows).tobytes(), frame_step)
        if key not in self._fast_cache:
            A, phi, j = self.A[rows], self.phi[rows], self._frames[::frame_step]
            g = self.gain[j - 1]
            self._fast_cache[key] = (A[:, j].astype(np.float32), (g * (A[:, j] - A[:, j - 1])).astype(np.float32),
                                     _mod_2pi(phi[:, j]).astype(np.float32),
                                     (g * (phi[:, j] - phi[:, j - 1])).astype(np.float32), g.astype(np.float32))
        return self._fast_cache[key]

    def rho(self, S: int, N: int, direction: str, readout: float, rows: slice | np.ndarray = slice(None),
            rigid: bool = True):
        """``(rho_j, energy_j, At, pt)`` of candidate ``{S, N}`` at ``(direction, readout)``; ``rows`` selects columns.

        ``energy_j`` is ``sum_i |z_i|^2`` of the ODS :func:`coherence` scores (rigid motion removed if
        ``rigid``), 0 on the frames out of ``gate``. Each column is interpolated to ``t_1j = t_j`` between
        its samples at ``t_{j-1} + tau_i`` and ``t_j + tau_i`` (``tau_i = i / f_sh``): the real frame spacing.
        """
        d = delays_frames(self.x[rows], self.n_image_columns, direction, readout)
        At, pt = unfold(self.A[rows], self.phi[rows], S, N, d[:, None] * self.gain)
        rho, _, energy = coherence(At, pt, rigid, energy=True)
        return rho, energy * self.gate, At, pt

    @property
    def common_dt_s(self) -> np.ndarray:
        """Intervals between the common times ``t_1j`` of :meth:`rho`'s output (``j = 1 .. n_frames - 1``), s."""
        return np.diff(self.t_s[1:])

    def score(self, S: int, N: int, direction: str, readout: float, rows: slice | np.ndarray = slice(None),
              rigid: bool = True, frame_step: int = 1) -> float:
        """:func:`score` of ``rho`` for a candidate, fast: ``(1 + sum_j |sum_i z_ij^2| / sum_ij |z_ij|^2) / 2``.

        Float32 on small angles only: ``phi~ = S phi_j - d g_j (S dphi_j + 2 pi N)`` modulo 2 pi (``2 pi N j``
        vanishes), ``phi_j`` stored modulo 2 pi. The score only depends on ``|sum z^2|`` and ``sum |z|^2``, which
        conjugating every ``z`` leaves alone: ``S phi~ = phi_j - d g_j (dphi_j + 2 pi S N)`` is used instead.
        """
        d = delays_frames(self.x[rows], self.n_image_columns, direction, readout).astype(np.float32)[:, None]
        return float(_fast_score(*self._fast(rows, frame_step), d, S * N, rigid))

    def scores(self, S: int, N: int, direction: str, readouts: np.ndarray, rows: slice | np.ndarray = slice(None),
               rigid: bool = True, frame_step: int = 1) -> np.ndarray:
        """:meth:`score` at each of ``readouts`` at once (one array operation over the grid), shape ``(len(readouts),)``.

        A column's delay is linear in the readout (``i c / N_C`` frames), so the grid is a leading axis.
        """
        base = delays_frames(self.x[rows], self.n_image_columns, direction, 1.0).astype(np.float32)
        d = np.asarray(readouts, dtype=np.float32)[:, None, None] * base[None, :, None]
        return _fast_score(*self._fast(rows, frame_step), d, S * N, rigid)


def _fast_score(a1, da, p, dp, g, d, SN: int, rigid: bool) -> np.ndarray:
    """:meth:`View.score` from its fast-path arrays (``View._fast``) and delays ``d`` (frames; columns, 1 or
    (readouts, columns, 1)): the score per leading index of ``d`` (a 0-d array for 2-D delays)."""
    At = a1 - d * da
    ang = p - d * (dp + np.float32(TWO_PI * SN) * g)
    zr, zi = np.cos(ang), np.sin(ang)
    zr *= At
    zi *= At
    if rigid:
        zr -= zr.mean(axis=-2, keepdims=True)
        zi -= zi.mean(axis=-2, keepdims=True)
    rr, ii = np.einsum("...kj,...kj->...j", zr, zr), np.einsum("...kj,...kj->...j", zi, zi)
    re, im = rr - ii, 2 * np.einsum("...kj,...kj->...j", zr, zi)
    e = rr.sum(axis=-1, dtype=np.float64) + ii.sum(axis=-1, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = 0.5 * (1.0 + np.hypot(re, im).sum(axis=-1, dtype=np.float64) / e)
    return np.where(e > 0, out, 0.5)

def _local_phase_fit(w: np.ndarray, step: np.ndarray, beta: np.ndarray, n_win: int) -> tuple[np.ndarray, np.ndarray]:
    """Envelope and grid phase of each row of ``w`` from a local fit at the real frame times (jitter correction).

    ``w_j = Re(c_j e^{i Theta_j})`` with ``Theta_j = Psi_j + beta_j``, ``Psi`` the grid phase (cumulative sum of
    ``step``, the aliased phase step per frame, rad) and ``beta`` the jitter phase: ``c``, a complex amplitude
    per row, is fitted by least squares over ``n_win`` frames centred on each (a 2 x 2 system per row and frame,
    every sum a moving one). Exact in ``beta`` (no linearisation), so it holds for any jitter; it assumes ``c``
    nearly constant over the window. Returns ``|c|`` and the unwrapped phase of ``c e^{i Psi}``.
    """
    n_win = max(3, int(n_win) | 1)
    psi = np.concatenate([[0.0], np.cumsum(step[1:])])  # angles in float64, the per-row work in float32
    ct, st = np.cos(psi + beta), np.sin(psi + beta)

    def moving(y):
        return moving_mean(y, n_win, axis=-1, mode="constant")

    scc, sss, scs = moving(ct * ct), moving(st * st), moving(ct * st)
    # w ~ a cos Theta - b sin Theta: the normal equations [[scc, -scs], [-scs, sss]] (a, b) = (swc, -sws)
    det = np.maximum(scc * sss - scs * scs, 1e-6 * (scc + sss) ** 2 + 1e-300)
    w32 = np.asarray(w, dtype=np.float32)
    swc, sws = moving(w32 * ct.astype(np.float32)), moving(w32 * st.astype(np.float32))
    rot = np.exp(1j * psi) / det  # q = (a + i b) e^{i Psi}, the 1 / det folded in
    q = (swc * (sss * rot).astype(np.complex64) - sws * (scs * rot).astype(np.complex64)
         + 1j * (swc * (scs * rot).astype(np.complex64) - sws * (scc * rot).astype(np.complex64)))
    phi = np.empty(q.shape)
    phi[:, 0] = np.angle(q[:, 0])
    phi[:, 1:] = np.angle(q[:, 1:] * np.conj(q[:, :-1]))
    return np.abs(q).astype(float), np.cumsum(phi, axis=1, out=phi)


def frame_grid(t_s: np.ndarray) -> tuple[float, np.ndarray]:
    """The regular grid ``t0 + j T`` nearest (least squares) to frame times ``t_j``: ``(T, t_j - t0 - j T)``."""
    t = np.asarray(t_s, dtype=float)
    if len(t) < 2:
        return 1.0, np.zeros(len(t))
    j = np.arange(len(t), dtype=float)
    T, t0 = np.polyfit(j, t, 1)
    return float(T), t - (t0 + T * j)


@dataclass
class Candidate:
    """The best interpretation of the views found by :func:`search`."""

    direction: str
    readout: float
    SN: dict[str, tuple[int, int]]
    score: float
    table: dict = field(repr=False)  # (view, direction, S, N) -> score at the middle readout
    #: per direction tried: its best ``readout`` on the grid, the ``SN`` per view and their ``scores``
    by_direction: dict = field(default_factory=dict, repr=False)
    #: the views as scored: corrected for the frame times with their ``SN`` (:meth:`View.corrected`), by name
    views: dict = field(default_factory=dict, repr=False)


def _strong_rows(view: View, max_rows: int) -> np.ndarray:
    """Indices of the columns to use in the search: the moving ones (high mean envelope), at most ``max_rows``."""
    amp = view.A.mean(axis=1)
    keep = np.flatnonzero(amp >= 0.2 * amp.max()) if amp.max() > 0 else np.arange(len(amp))
    step = max(1, int(np.ceil(len(keep) / max_rows)))
    return keep[::step]


def search(views: list[View], *, n_max: int = 4, readouts: np.ndarray | None = None,
           directions: tuple[str, ...] = SCAN_DIRECTIONS, max_rows: int = 64, refine: bool = True, rigid: bool = True,
           bounds: tuple[float, float] = (C_MIN, C_MAX)) -> Candidate:
    """Choose scan direction, readout fraction and ``{S, N}`` per view by maximising the weighted mean ``rho``.

    Coarse to fine: every ``{S, N}`` (``S`` in +-1, ``N`` in 1..n_max) of
    every view and direction is scored at the middle readout of the grid, on about ``TABLE_FRAMES`` of the
    frames that count (a wrong ``{S, N}`` loses by far more than an ``f_sh`` 8 % off or the subsampling costs)
    and each view keeps its best ``{S, N}`` per direction; on irregular frame times the table's best
    ``JITTER_RESCORE`` per view and direction are first scored again, each on the search's rows corrected for
    the frame times with it (:meth:`View.corrected`), and each view's rows are corrected with the ``{S, N}``
    kept (the full view only for the one chosen in the end); those are scored on the grid (every other point,
    then the best one's neighbours: :func:`_grid_max`), the direction and
    readout maximising the sum over views win, and the readout is refined
    (:func:`refine_readout`) on all the frames.

    Parameters
    ----------
    views : list of View
    n_max : int
        Largest ``N`` tried.
    readouts : ndarray, optional
        Grid of ``c = f_fr N_C / f_sh`` (default 0.85 .. 1.0 by 0.0125).
    directions : tuple of str
        Scan directions tried (both by default).
    max_rows : int
        Columns used per view in the search (the strongest, evenly spread); the refinement uses them too.
    refine : bool
        Refine the readout after the grid (False: keep the grid's best, e.g. to force a readout).
    rigid : bool
        Score rigid-motion-blind ``rho`` (:func:`coherence`); False: the paper's.
    bounds : (float, float)
        The readouts the refinement may reach (default ``[C_MIN, C_MAX]``; :func:`prior_readouts`' ends for a
        known readout).

    Returns
    -------
    Candidate
    """
    readouts = np.linspace(C_MIN, C_MAX, 13) if readouts is None else np.asarray(readouts, dtype=float)
    mid = float(readouts[len(readouts) // 2])  # a wrong {S, N} loses by far more than an f_sh 8 % off costs
    rows = {v.name: _strong_rows(v, max_rows) for v in views}
    sn_list = [(S, N) for N in range(1, n_max + 1) for S in (-1, 1)]
    # the {S, N} table on every step-th frame that counts: a wrong {S, N} loses by far more than that costs
    step = {v.name: max(1, len(v._frames) // TABLE_FRAMES) for v in views}
    with ThreadPoolExecutor(pool_size(len(views))) as pool:  # one view per core (numpy releases the GIL)
        table = {}
        for part in pool.map(lambda v: {(v.name, d, S, N): v.score(S, N, d, mid, rows[v.name], rigid, step[v.name])
                                        for d in directions for S, N in sn_list}, views):
            table.update(part)

        # jittered frames: the search's rows as views of their own, corrected per {S, N} (a correction costs ~rows);
        # the full views are corrected only for the {S, N} chosen in the end
        subs = {v.name: v if v.regular else View(v.name, v.w[rows[v.name]], v.x[rows[v.name]], v.n_image_columns,
                                                 v.f_fr_hz, v.min_alias_hz, v.t_s) for v in views}
        srows = {v.name: rows[v.name] if v.regular else slice(None) for v in views}

        def rescore(v):  # jittered frames: the raw table's best few {S, N} again, each on its own corrected view
            best = {sn for d in directions
                    for sn in sorted(sn_list, key=lambda sn: -table[(v.name, d, *sn)])[:JITTER_RESCORE]}
            sub = subs[v.name]
            return {(v.name, d, S, N): sub.corrected(S, N).score(S, N, d, mid, slice(None), rigid, step[v.name])
                    for d in directions for S, N in best}

        for part in pool.map(rescore, [v for v in views if not v.regular]):
            table.update(part)
        by_direction, scored = {}, {}
        for d in directions:
            chosen = {v.name: max(sn_list, key=lambda sn: table[(v.name, d, *sn)]) for v in views}
            cviews = scored[d] = list(pool.map(lambda v: subs[v.name].corrected(*chosen[v.name]), views))

            def at(ks, cviews=cviews):  # (k, [score per view]) for the grid indices ks
                per_view = pool.map(lambda v: [v.score(*chosen[v.name], d, readouts[k], srows[v.name], rigid)
                                               for k in ks], cviews)
                return dict(zip(ks, (list(sc) for sc in zip(*per_view))))

            per_c = _grid_max(at, len(readouts))
            k = max(per_c, key=lambda k: sum(per_c[k]))
            by_direction[d] = {"readout": float(readouts[k]), "SN": chosen,
                               "scores": {v.name: per_c[k][i] for i, v in enumerate(views)}}
    direction = max(by_direction, key=lambda d: sum(by_direction[d]["scores"].values()))
    best = by_direction[direction]
    c, chosen, total = best["readout"], best["SN"], sum(best["scores"].values())
    if refine:
        step = float(readouts[1] - readouts[0]) if len(readouts) > 1 else 0.01
        c, total = refine_readout(scored[direction], direction, chosen, c, step=step, rows=srows, rigid=rigid,
                                  bounds=bounds)
    return Candidate(direction=direction, readout=c, SN=chosen, score=total / len(views), table=table,
                     by_direction=by_direction, views={v.name: v.corrected(*chosen[v.name]) for v in views})


def _grid_max(at, n: int) -> dict:
    """Scores on the grid points needed to find the best of ``n``: every other point, then the best one's neighbours.

    ``at(ks)`` returns ``{k: [score per view]}``; the best is that of the largest sum. The total
    score is smooth and unimodal in the readout (one peak, about 0.1 wide, over a grid step of 0.0125), so the
    coarse grid's best is the fine grid's best or next to it.
    """
    scores = at(list(range(0, n, 2)) + ([n - 1] if n > 1 and (n - 1) % 2 else []))
    k = max(scores, key=lambda k: sum(scores[k]))
    scores.update(at([i for i in (k - 1, k + 1) if 0 <= i < n and i not in scores]))
    return scores


def refine_readout(views: list[View], direction: str, SN: dict[str, tuple[int, int]], c0: float, *, step: float,
                   rows: dict | None = None, rigid: bool = True,
                   bounds: tuple[float, float] = (C_MIN, C_MAX)) -> tuple[float, float]:
    """Refine the readout fraction around ``c0`` (bounded scalar search, +-step, within ``bounds``).

    Returns ``(c, sum over views of the score)`` (the paper's ``f_sh = argmax sum_j rho_j``, energy-weighted).
    """
    rows = rows or {v.name: slice(None) for v in views}

    def cost(c):
        return -sum(v.score(*SN[v.name], direction, c, rows[v.name], rigid) for v in views)

    lo, hi = max(bounds[0], c0 - step), min(bounds[1], c0 + step)
    res = minimize_bounded(cost, lo, hi, xatol=2e-5)
    c, val = (float(res.x), -float(res.fun))
    base = -cost(c0)
    return (c, val) if val >= base else (c0, base)


def prior_readouts(c_hint: float, *, half_width: float = PRIOR_HALF_WIDTH, n: int = PRIOR_POINTS) -> np.ndarray:
    """The readout grid of a prior centred on a known readout fraction ``c_hint`` (from the same phone's C1 video).

    ``c_hint (1 +- half_width)``, clipped to the phone's range ``[PHONE_C_MIN, PHONE_C_MAX]``, ``n`` points: C2
    then chooses ``{S, N}`` among the interpretations that fit this camera, and refines ``f_sh`` within it
    (:func:`search` with ``bounds`` the grid's ends). Paper Sec. 4.2: ``f_sh`` "eventually ... estimated
    through C1".
    """
    lo = float(np.clip(c_hint * (1 - half_width), PHONE_C_MIN, PHONE_C_MAX))
    hi = float(np.clip(c_hint * (1 + half_width), PHONE_C_MIN, PHONE_C_MAX))
    return np.linspace(lo, hi, n) if hi > lo else np.array([lo])


@dataclass
class Rival:
    """The best interpretation of the views that unfolds some view with another ``{S, N}`` than a candidate's.

    ``score`` is comparable with :attr:`Candidate.score` (mean over views of the weighted mean ``rho``).
    """

    direction: str
    readout: float
    SN: dict[str, tuple[int, int]]
    score: float


def rival(views: list[View], cand: Candidate, readouts: np.ndarray, *, directions: tuple[str, ...] = SCAN_DIRECTIONS,
          n_max: int = 4, max_rows: int = 64, rigid: bool = True) -> Rival | None:
    """The best other ``{S, N}`` for the views over ``readouts`` and ``directions``: is ``cand`` the only fit?

    C2 alone identifies each mode's column phase gradient, i.e. the product ``f x readout``: another
    ``{S, N}`` (another ``f``) with another readout may fit nearly as well (a phone reading out in 70 % of
    the frame period: ``docs/solvers-c2.md``). Every ``{S, N}`` of every view is scored on the grid (on
    about ``RIVAL_FRAMES`` frames); per direction and readout, the views' best
    ``{S, N}`` sum, and if that is ``cand``'s own, the best sum with one view at its second best. The best
    such interpretation is refined (:func:`refine_readout`, on every frame, as ``cand`` was).

    Returns
    -------
    Rival or None
        None when every interpretation on the grid is ``cand``'s (a single ``{S, N}`` per view, ``n_max`` 1).
    """
    readouts = np.asarray(readouts, dtype=float)
    rows = {v.name: _strong_rows(v, max_rows) for v in views}
    step = {v.name: max(1, len(v._frames) // RIVAL_FRAMES) for v in views}
    sn_list = [(S, N) for N in range(1, n_max + 1) for S in (-1, 1)]
    with ThreadPoolExecutor(pool_size(len(views))) as pool:  # tables[view][direction, {S, N}, readout]
        tables = list(pool.map(lambda v: np.array([[v.scores(S, N, d, readouts, rows[v.name], rigid, step[v.name])
                                                    for S, N in sn_list] for d in directions]), views))
    best: tuple[float, int, int, tuple[int, ...]] | None = None
    for di in range(len(directions)):
        for ci in range(len(readouts)):
            order = [np.argsort(-t[di, :, ci]) for t in tables]
            top = tuple(int(o[0]) for o in order)
            options = [top] if any(sn_list[k] != cand.SN[v.name] for k, v in zip(top, views)) else [
                top[:i] + (int(order[i][1]),) + top[i + 1:] for i in range(len(views)) if len(sn_list) > 1]
            for ks in options:
                total = sum(float(t[di, k, ci]) for t, k in zip(tables, ks))
                if best is None or total > best[0]:
                    best = (total, di, ci, ks)
    if best is None:
        return None
    _, di, ci, ks = best
    direction, SN = directions[di], {v.name: sn_list[k] for v, k in zip(views, ks)}
    srows = {v.name: rows[v.name] if v.regular else slice(None) for v in views}
    subs = [v if v.regular else View(v.name, v.w[rows[v.name]], v.x[rows[v.name]], v.n_image_columns, v.f_fr_hz,
                                     v.min_alias_hz, v.t_s).corrected(*SN[v.name]) for v in views]
    c_step = float(readouts[1] - readouts[0]) if len(readouts) > 1 else 0.01
    c, total = refine_readout(subs, direction, SN, float(readouts[ci]), step=c_step, rows=srows, rigid=rigid,
                              bounds=(float(readouts[0]), float(readouts[-1])))
    return Rival(direction, c, SN, total / len(views))


def instantaneous_frequency(At: np.ndarray, pt: np.ndarray, f_fr_hz: float,
                            dt_s: np.ndarray | None = None) -> np.ndarray:
    """The paper's ``f_j = f_fr <phi~(t_1j) - phi~(t_1,j-1)> / 2 pi``, averaged over columns with ``A~^2`` weights.

    ``dt_s`` (shape ``(n_frames - 1,)``): the real intervals ``t_1j - t_1,j-1`` (:attr:`View.common_dt_s`),
    ``f_j = <dphi~> / (2 pi dt_j)``; default ``1 / f_fr``.
    Returns an array of the same length as the frames of ``At`` (the first value repeats the second).
    """
    dphi = np.diff(pt, axis=1)
    wgt = At[:, 1:] * At[:, :-1]
    tot = wgt.sum(axis=0)
    d = (wgt * dphi).sum(axis=0) / np.where(tot > 0, tot, 1.0)
    f = f_fr_hz * d / TWO_PI if dt_s is None else d / (TWO_PI * np.asarray(dt_s, dtype=float))
    return np.concatenate([f[:1], f])


def rigid_envelope_frequency(At: np.ndarray, pt: np.ndarray, f_fr_hz: float,
                             dt_s: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Space-averaged envelope and instantaneous frequency of the ODS with the rigid motion removed (beyond the paper).

    With ``z = A~ e^{i phi~}`` and ``zc = z - mean_i z`` (each frame's column mean removed, as in
    :func:`coherence`), the envelope is ``mean_i |zc|`` and the frequency the ``|zc_j zc_{j-1}|``-weighted
    mean of the phase step of ``zc``, unwrapped around the step of ``phi~``. The shaker's base motion (in
    phase with the drive) would otherwise add to the modal envelope and bias the resonance fit
    (the figures are in ``docs/solvers-c2.md``). ``dt_s`` as in
    :func:`instantaneous_frequency`.

    Returns
    -------
    envelope, f_hz : ndarray, shape (n_frames,)
        (``f_hz[0]`` repeats ``f_hz[1]``.)
    """
    e = phasor(pt)
    zc = At.astype(np.float32) * e
    zc -= zc.mean(axis=0)
    y = zc * np.conj(e)  # zc without the phase phi~: y_j conj(y_{j-1}) = zc_j conj(zc_{j-1}) e^{-i step}
    prod = y[:, 1:] * np.conj(y[:, :-1])
    wgt = np.abs(prod).astype(float)
    tot = wgt.sum(axis=0)
    step = np.diff(pt, axis=1)
    d = ((step + np.angle(prod)) * wgt).sum(axis=0) / np.where(tot > 0, tot, 1.0)
    f = f_fr_hz * d / TWO_PI if dt_s is None else d / (TWO_PI * np.asarray(dt_s, dtype=float))
    return np.abs(zc).mean(axis=0, dtype=np.float64), np.concatenate([f[:1], f])


def smooth(y: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples (odd; shorter near the ends)."""
    n = max(1, int(n) | 1)
    if n == 1 or len(y) < 2:
        return np.asarray(y, dtype=float).copy()
    k = np.ones(n)
    return np.convolve(y, k, mode="same") / np.convolve(np.ones(len(y)), k, mode="same")


def mode_frequency(envelope: np.ndarray, f_hz: np.ndarray, f_fr_hz: float, *, smooth_s: float = 0.5,
                   ) -> tuple[float, int]:
    """The mode's frequency: the instantaneous frequency at the frame of maximal (smoothed) envelope.

    The paper reads ``f_j`` at ``argmax_j sum_i A~``. Beyond it: the envelope
    and ``f_j`` are first smoothed over ``smooth_s`` (a centred moving
    average), and the peak is located to a fraction of a frame by a
    parabola through the three smoothed values around the maximum,
    ``f`` being interpolated there -- a single-frame ``f_j`` is noisy where
    the aliased frequency is small.

    Returns
    -------
    f_hz : float
    j_peak : int
        Index (into ``envelope``) of the frame of maximal smoothed envelope.
    """
    n = max(1, int(round(smooth_s * f_fr_hz)))
    e = smooth(envelope, n)
    fs = smooth(f_hz, n)
    j = int(np.argmax(e))
    if 0 < j < len(e) - 1:
        den = e[j - 1] - 2 * e[j] + e[j + 1]
        u = 0.5 * (e[j - 1] - e[j + 1]) / den if den < 0 else 0.0
        u = float(np.clip(u, -1, 1))
        k = j + (1 if u > 0 else -1)
        return float(fs[j] + abs(u) * (fs[k] - fs[j])), j
    return float(fs[j]), j


@dataclass
class Resonance:
    """A mode fitted by :func:`fit_resonance`."""

    f0_hz: float
    zeta: float
    ok: bool
    frames: tuple[int, int]  # fitted frame range [start, stop)


def fit_resonance(envelope: np.ndarray, f_hz: np.ndarray, f_fr_hz: float, f_init_hz: float, *,
                  smooth_s: float = 0.5, level: float = 0.3, t_s: np.ndarray | None = None) -> Resonance:
    """Natural frequency and damping from the swept response's envelope and unfolded frequency (constant-drive fit).

    Parameters
    ----------
    envelope : ndarray, shape (n_frames,)
        Space-averaged envelope ``r_j`` of the view.
    f_hz : ndarray, shape (n_frames,)
        Unfolded instantaneous frequency ``f_j`` (:func:`instantaneous_frequency`).
    f_fr_hz : float
        Frame rate.
    f_init_hz : float
        Starting value (:func:`mode_frequency`).
    smooth_s : float
        Savitzky-Golay window (cubic) for the derivatives.
    level : float
        Frames used: the run around the envelope maximum where the smoothed envelope exceeds ``level`` times it.
    t_s : ndarray, shape (n_frames,), optional
        The frames' times (default ``j / f_fr``). Irregular ones: ``envelope`` and ``f_hz`` are first
        interpolated (linearly) to the regular grid nearest them (:func:`frame_grid`), on which the
        Savitzky-Golay derivatives are taken; ``frames`` are then indices of that grid.

    Returns
    -------
    Resonance
        ``ok`` is False (and ``f0_hz`` is ``f_init_hz``) when the fit fails or lands implausibly
        (more than 1 Hz from the start, damping outside (0, 0.1), fewer than 2 s of frames).
    """
    n = len(envelope)
    win = max(5, int(round(smooth_s * f_fr_hz)) | 1)
    if n < 2 * win:
        return Resonance(f_init_hz, float("nan"), False, (0, n))
    dt = 1.0 / f_fr_hz
    if t_s is not None:
        dt, off = frame_grid(t_s)
        if np.abs(off).max() >= REGULAR_S:
            grid = np.asarray(t_s, dtype=float) - off
            envelope, f_hz = np.interp(grid, t_s, envelope), np.interp(grid, t_s, f_hz)
        else:
            dt = 1.0 / f_fr_hz
    r, r1, r2 = savgol_derivatives(envelope, win, 3, 3, dt)
    w, w1 = (TWO_PI * d for d in savgol_derivatives(f_hz, win, 3, 2, dt))
    jm = int(np.argmax(r))
    above = r > level * r[jm]
    lo, hi = next((a, b) for a, b in true_runs(above) if a <= jm < b)
    if hi - lo < 2 * f_fr_hz:
        return Resonance(f_init_hz, float("nan"), False, (lo, hi))
    r, r1, w = r[lo:hi], r1[lo:hi], w[lo:hi]
    m0 = r2[lo:hi] - r * w * w + 1j * (2 * r1 * w + r * w1[lo:hi])
    m1 = r1 + 1j * r * w

    def residuals_and_jacobian(p):
        f0, zeta, F = p
        w0 = TWO_PI * f0
        z = w0 * w0 * r + 2 * zeta * w0 * m1 + m0
        mag = np.abs(z)
        unit = np.conj(z) / np.maximum(mag, 1e-300)  # d|z| = Re(conj(z) dz) / |z|
        d_f0 = (unit * (TWO_PI * (2 * w0 * r + 2 * zeta * m1))).real / F
        d_zeta = (unit * (2 * w0 * m1)).real / F
        return mag / F - 1.0, np.column_stack([d_f0, d_zeta, -mag / (F * F)])

    w0 = TWO_PI * f_init_hz
    F0 = float(np.median(np.abs(w0 * w0 * r + 0.01 * w0 * m1 + m0)))
    if not F0 > 0:
        return Resonance(f_init_hz, float("nan"), False, (lo, hi))
    try:
        sol = levenberg_marquardt(residuals_and_jacobian, [f_init_hz, 0.005, F0], [0.1, 0.001, F0])
    except (ValueError, np.linalg.LinAlgError):
        return Resonance(f_init_hz, float("nan"), False, (lo, hi))
    f0, zeta, _ = (float(v) for v in sol.x)
    ok = bool(sol.success and abs(f0 - f_init_hz) < 1.0 and 0 < zeta < 0.1)
    return Resonance(f0 if ok else f_init_hz, zeta, ok, (lo, hi))


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` of the True runs of a 1-D boolean array."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(m))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))
