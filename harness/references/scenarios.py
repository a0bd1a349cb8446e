"""Synthetic soundtracks with exact truth, for the tests and the benchmark.

Built only from the harness's own tape and phone models (:mod:`harness.synth.zebra`,
:mod:`harness.synth.phone`): the probe's TTL for an angle law, recorded
through a phone input, on an audio clock that lags the video by ``audio_lag_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.conventions import SURVISHNO_AUDIO_LAG_S, frame_times_s, mean_speed_over_frames_hz
from harness.synth import phone, zebra

#: A SURVISHNO-like speed profile (s, rev/s): still, negative set points and ramps up to 14 rev/s, then a stop.
SURVISHNO_LIKE_KNOTS = ((0.0, 0.0), (1.0, 0.0), (3.0, -3.0), (8.0, -3.0), (10.0, -6.5), (16.0, -6.5),
                        (19.0, -10.0), (25.0, -10.0), (28.0, -14.0), (35.0, -14.0), (38.5, 0.0), (40.0, 0.0))


@dataclass(frozen=True)
class PiecewiseLinearSpeed:
    """An angle law whose speed is piecewise linear between knots, plus an angle-locked ripple.

    ``theta(t) = Theta0(t) + ripple / (2 pi) * sin(2 pi Theta0(t) + ripple_phase)``: the speed is
    ``Theta0'(t) * (1 + ripple * cos(...))``, a relative ripple ``ripple`` once per revolution.
    """

    knots: tuple
    ripple: float = 0.0
    ripple_phase: float = 0.3

    def base(self, t: np.ndarray) -> np.ndarray:
        tk = np.array([k[0] for k in self.knots], dtype=float)
        wk = np.array([k[1] for k in self.knots], dtype=float)
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (wk[1:] + wk[:-1]) * np.diff(tk))))
        t = np.asarray(t, dtype=float)
        i = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
        dt = np.clip(t - tk[i], None, None)
        slope = (wk[i + 1] - wk[i]) / (tk[i + 1] - tk[i])
        inside = cum[i] + wk[i] * dt + 0.5 * slope * dt ** 2
        return np.where(t < tk[0], wk[0] * (t - tk[0]),
                        np.where(t > tk[-1], cum[-1] + wk[-1] * (t - tk[-1]), inside))

    def __call__(self, t: np.ndarray) -> np.ndarray:
        th = self.base(t)
        if self.ripple:
            th = th + self.ripple / (2 * np.pi) * np.sin(2 * np.pi * th + self.ripple_phase)
        return th


@dataclass
class C1Scenario:
    """A C1 soundtrack and its truth."""

    samples: np.ndarray
    rate_hz: float
    f_fr_hz: float
    audio_lag_s: float
    n_marks: int
    widths_rev: np.ndarray
    law_video: PiecewiseLinearSpeed
    t_frames_s: np.ndarray
    truth_ias_hz: np.ndarray
    edge_times_audio_s: np.ndarray


def c1_scenario(*, n_marks: int = 36, odd_ratio: float = 0.6, odd_mark: int = 7, jitter_std: float = 0.0,
                ripple: float = 0.0, knots=SURVISHNO_LIKE_KNOTS, duration_s: float | None = None,
                rate_hz: float = 48000.0, f_fr_hz: float = 30.0, audio_lag_s: float = SURVISHNO_AUDIO_LAG_S, snr_db: float = 40.0,
                highpass_hz: float = 20.0, clip: float = 0.9, polarity: int = 1, stereo: bool = False,
                duty: float = 0.5, phase_rev: float = 0.137, seed: int = 0) -> C1Scenario:
    """A TTL soundtrack of a zebra tape for a speed profile, recorded by a phone, with the exact frame truth."""
    rng = np.random.default_rng(seed)
    widths = zebra.mark_widths_rev(n_marks, odd_mark=odd_mark, odd_ratio=odd_ratio, jitter_std=jitter_std, rng=rng)
    law = PiecewiseLinearSpeed(tuple(knots), ripple=ripple)
    duration_s = float(knots[-1][0]) if duration_s is None else duration_s
    n = int(round(duration_s * rate_hz))

    def law_audio(tau):
        return law(np.asarray(tau) - audio_lag_s)

    ttl, edges_t = zebra.probe_ttl(law_audio, widths, n, rate_hz, duty=duty, phase_rev=phase_rev)
    x = phone.phone_input(ttl, rate_hz, rng=rng, highpass_hz=highpass_hz, clip=clip, snr_db=snr_db, polarity=polarity)
    if stereo:
        other = phone.phone_input(ttl, rate_hz, rng=rng, highpass_hz=highpass_hz, clip=clip, snr_db=snr_db - 6,
                                  polarity=-polarity, gain=0.3)
        x = np.column_stack([other, x])
    n_frames = int(np.floor((duration_s - max(audio_lag_s, 0.0)) * f_fr_hz))
    tf = frame_times_s(n_frames, f_fr_hz)
    truth = np.abs(mean_speed_over_frames_hz(law, tf, f_fr_hz))
    return C1Scenario(samples=x, rate_hz=rate_hz, f_fr_hz=f_fr_hz, audio_lag_s=audio_lag_s, n_marks=n_marks,
                      widths_rev=widths, law_video=law, t_frames_s=tf, truth_ias_hz=truth, edge_times_audio_s=edges_t)


def e_score(candidate: np.ndarray, reference: np.ndarray) -> float:
    """The paper's E over common frames (Sec. 3.5), every frame weighted alike.

    :func:`harness.scoring.e_score` with uniform weights: ``sum((cand - ref)^2) / sum(ref^2)``
    (the scorer's trapezoid weights differ only by halving the two end frames).
    """
    from harness.scoring import e_score as scored

    reference = np.asarray(reference, float)
    return scored(reference, np.asarray(candidate, float), np.ones(reference.shape))


#: A SURVISHNO-like shaker sweep (s, Hz): 2 f_fr, then the direct and the shadow modes.
SHAKER_KNOTS = ((0.0, 60.0), (5.0, 60.0), (8.0, 58.6), (20.0, 58.6), (24.0, 55.0), (36.0, 55.0), (40.0, 57.0))


@dataclass
class C2Scenario:
    """A C2 soundtrack (the function generator's sine) and its truth."""

    samples: np.ndarray
    rate_hz: float
    f_fr_hz: float
    audio_lag_s: float
    phase_video: PiecewiseLinearSpeed
    t_frames_s: np.ndarray
    truth_f_hz: np.ndarray


def c2_scenario(*, knots=SHAKER_KNOTS, rate_hz: float = 48000.0, f_fr_hz: float = 30.0, audio_lag_s: float = SURVISHNO_AUDIO_LAG_S,
                snr_db: float = 40.0, highpass_hz: float = 20.0, clip: float = 0.9, gain: float = 0.8,
                polarity: int = 1, stereo: bool = False, seed: int = 0) -> C2Scenario:
    """The generator's sine for a frequency profile, recorded by a phone, with the exact frame truth."""
    rng = np.random.default_rng(seed)
    phase = PiecewiseLinearSpeed(tuple(knots))
    duration_s = float(knots[-1][0])
    n = int(round(duration_s * rate_hz))
    tau = np.arange(n) / rate_hz
    x = np.sin(2 * np.pi * phase(tau - audio_lag_s) + 0.4)
    y = phone.phone_input(x, rate_hz, rng=rng, highpass_hz=highpass_hz, clip=clip, snr_db=snr_db, gain=gain,
                          polarity=polarity)
    if stereo:
        y = np.column_stack([0.01 * rng.standard_normal(n).astype(np.float32), y])
    n_frames = int(np.floor((duration_s - max(audio_lag_s, 0.0)) * f_fr_hz))
    tf = frame_times_s(n_frames, f_fr_hz)
    truth = mean_speed_over_frames_hz(phase, tf, f_fr_hz)
    return C2Scenario(samples=y, rate_hz=rate_hz, f_fr_hz=f_fr_hz, audio_lag_s=audio_lag_s, phase_video=phase,
                      t_frames_s=tf, truth_f_hz=truth)


def aac_round_trip(x: np.ndarray, rate: int, path, bit_rate: int = 128_000) -> tuple[np.ndarray, float]:
    """Encode to AAC in an MP4 container with PyAV and decode back; returns samples and time of sample 0."""
    import av

    x = np.asarray(x, np.float32).reshape(len(x), -1)
    layout = "mono" if x.shape[1] == 1 else "stereo"
    with av.open(str(path), "w") as c:
        s = c.add_stream("aac", rate=rate)
        s.bit_rate = bit_rate
        s.layout = layout
        for i in range(0, len(x), 1024):
            f = av.AudioFrame.from_ndarray(np.ascontiguousarray(x[i:i + 1024].T), format="fltp", layout=layout)
            f.sample_rate = rate
            f.pts = i
            for p in s.encode(f):
                c.mux(p)
        for p in s.encode(None):
            c.mux(p)
    out, t0 = [], None
    with av.open(str(path)) as c:
        for fr in c.decode(c.streams.audio[0]):
            if t0 is None:
                t0 = float(fr.pts * fr.time_base) if fr.pts is not None else 0.0
            out.append(fr.to_ndarray())
    return np.concatenate(out, axis=1).T, t0
