"""References on noisy soundtracks: the measured SNR, the targets down to the floor, the refusal under it.

SNR as :func:`harness.synth.phone.add_noise` makes it (docs/references.md): the clean track's power over the
variance of white noise over the whole band. Targets against the exact truth: C1 E <= 1e-5 down to 6 dB,
C2 RMS <= 0.01 Hz down to its floor (6.6 dB at 48 kHz and 30 fps); under the floor, one line with the measured
SNR and the floor.
"""

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from harness.references import c1, edges, scenarios, shaker, snr


def _knots(top):
    """Still, up to the top speed, hold, stop: 3.3 s, about 30 revolutions at 25 rev/s."""
    return ((0.0, 0.0), (0.3, 0.0), (1.3, top), (2.6, top), (3.0, 0.0), (3.3, 0.0))


def _c1(snr_db, *, n_marks=60, top=25.0, seed=0, **kw):
    """A spliced tape (odd mark 0.6) with 0.5 % pitch jitter, filmed at 60 fps."""
    return scenarios.c1_scenario(knots=_knots(top), n_marks=n_marks, odd_ratio=kw.pop("odd_ratio", 0.6),
                                 jitter_std=0.005, f_fr_hz=60.0, snr_db=snr_db, seed=seed, **kw)


def _e(sc):
    r = c1.c1_reference(sc.samples, sc.rate_hz, sc.t_frames_s, sc.f_fr_hz, sc.audio_lag_s, sc.n_marks)
    return r, scenarios.e_score(r.ias_hz, sc.truth_ias_hz[np.searchsorted(sc.t_frames_s, r.t_s)])


@pytest.mark.parametrize("snr_db", [40.0, 10.0])
def test_measured_snr_is_the_generators(snr_db):
    sc = _c1(snr_db, seed=2)
    et = edges.detect_edges(sc.samples, sc.rate_hz)
    assert et.snr_db == pytest.approx(snr_db, abs=0.3)
    tone = scenarios.c2_scenario(knots=((0.0, 60.0), (2.0, 58.0)), snr_db=snr_db, seed=2)
    x = tone.samples
    assert snr.snr_db(x, snr.white_noise_std(x)) == pytest.approx(snr_db, abs=0.3)


def test_the_short_fast_tape_at_6_db():
    """Refused at 10 dB before the gate measured the noise away from the steps (the detector is mostly steps)."""
    r, e = _e(_c1(6.0, seed=1))
    assert e <= 1e-5  # measured 2.6e-6 (5.5-s profile)
    assert r.edges.snr_db == pytest.approx(6.0, abs=0.3) and r.edges.floor_snr_db < 6.0
    assert r.edges.t_s.size >= 2 * 60 * 20


@pytest.mark.slow
@settings(max_examples=6, deadline=None)
@given(n_marks=st.sampled_from([24, 36, 60]), top=st.floats(10.0, 25.0), snr_db=st.floats(-2.0, 40.0),
       sign=st.sampled_from([1, -1]), polarity=st.sampled_from([1, -1]), seed=st.integers(0, 999))
def test_c1_holds_its_target_or_refuses_under_the_floor(n_marks, top, snr_db, sign, polarity, seed):
    sc = _c1(snr_db, n_marks=n_marks, top=sign * top, seed=seed, polarity=polarity,
             odd_ratio=(0.6, 1.4)[seed % 2], odd_mark=seed % n_marks)
    try:
        r, e = _e(sc)
    except edges.NoEdges as exc:
        msg = str(exc)
        assert "\n" not in msg and "measured SNR" in msg and "floor" in msg
        measured = float(msg.split("measured SNR ")[1].split(" dB")[0])
        floor = float(msg.split("floor of ")[1].split(" dB")[0])
        assert measured == pytest.approx(snr_db, abs=0.5) and measured <= floor  # both to 0.1 dB
        assert snr_db < 6.0  # at 6 dB and above, every tape and speed here is taken
        return
    assert e <= 1e-5
    assert r.edges.snr_db >= r.edges.floor_snr_db


@pytest.mark.slow
def test_c1_under_the_floor_is_one_line_through_the_command(tmp_path, capsys):
    import soundfile as sf

    from harness import cli

    for snr_db, ok in ((10.0, True), (2.0, False)):
        sc = _c1(snr_db, seed=4)
        wav = tmp_path / f"c1_{snr_db:.0f}.wav"
        sf.write(wav, sc.samples, int(sc.rate_hz), subtype="FLOAT")
        out = tmp_path / f"out{snr_db:.0f}"
        rc = cli.main(["references", "c1", str(wav), "--marks", "60", "--audio-lag-ms", "127", "--fps", "60",
                       "-o", str(out)])
        err = capsys.readouterr().err.strip()
        if ok:
            meta = json.loads((out / "meta.json").read_text())["c1"]
            assert rc == 0 and meta["audio"]["snr_db"] == pytest.approx(10.0, abs=0.3)
            assert meta["audio"]["floor_snr_db"] < 6.0
        else:
            assert rc == 2 and not out.exists() and "\n" not in err
            assert wav.name in err and "measured SNR 2." in err and "floor of 5.5 dB" in err


#: A SURVISHNO-rate sweep (0.7 to 1.2 Hz/s) between 60 Hz (2 f_fr) and the modes: 8 s.
SWEEP = ((0.0, 60.0), (1.5, 60.0), (3.5, 58.6), (5.0, 58.6), (8.0, 55.0))


def _c2_rms(snr_db, seed=0, phase_knot_frames=None, **kw):
    sc = scenarios.c2_scenario(knots=SWEEP, snr_db=snr_db, seed=seed, **kw)
    tone = shaker.find_tone(sc.samples, sc.rate_hz, sc.f_fr_hz, phase_knot_frames=phase_knot_frames)
    r = tone.reference(sc.t_frames_s, sc.audio_lag_s)
    err = r.f_hz - sc.truth_f_hz[np.searchsorted(sc.t_frames_s, r.t_s)]
    return tone, float(np.sqrt(np.mean(err ** 2)))


def test_c2_at_8_db_within_a_hundredth_of_a_hertz():
    tone, rms = _c2_rms(8.0)
    assert rms <= 0.01  # measured 0.0069; 0.036 with the clean track's knot spacing (1.5 frames)
    assert tone.knot_s * 30 > 1.5 and tone.snr_db == pytest.approx(8.0, abs=0.3)
    _, fixed = _c2_rms(8.0, phase_knot_frames=1.5)
    assert fixed > 3 * rms


def _c2_floor_db(rate_hz: float, f_fr_hz: float = 30.0) -> float:
    """The SNR under which a C2 track is refused: where the widest knots' predicted noise reaches the limit."""
    noise_at_0_db = shaker.frequency_noise_hz(0.0, rate_hz, shaker.MAX_KNOT_FRAMES / f_fr_hz)
    return 20.0 * np.log10(noise_at_0_db / shaker.MAX_NOISE_HZ)


def test_c2_noise_model_holds_and_the_floor_refuses_under_it():
    """The noise model the knots and the floor rest on: the noise measured at the widest spacing (the error less the
    noiseless track's, frame by frame) is within 15 % of its prediction (the constant it replaced was 1.3 times too
    low); a track 0.3 dB above the floor is taken, 0.3 dB under it refused."""
    clean_sc = scenarios.c2_scenario(knots=SWEEP, snr_db=200.0, seed=0)
    clean = shaker.find_tone(clean_sc.samples, clean_sc.rate_hz, clean_sc.f_fr_hz,
                             phase_knot_frames=shaker.MAX_KNOT_FRAMES).reference(clean_sc.t_frames_s,
                                                                                 clean_sc.audio_lag_s)
    noise = []
    for seed in range(4):
        sc = scenarios.c2_scenario(knots=SWEEP, snr_db=10.0, seed=seed)
        r = shaker.find_tone(sc.samples, sc.rate_hz, sc.f_fr_hz, phase_knot_frames=shaker.MAX_KNOT_FRAMES).reference(
            sc.t_frames_s, sc.audio_lag_s)
        np.testing.assert_array_equal(r.t_s, clean.t_s)
        noise.append(np.mean((r.f_hz - clean.f_hz) ** 2))
    predicted = shaker.frequency_noise_hz(10.0, sc.rate_hz, shaker.MAX_KNOT_FRAMES / sc.f_fr_hz)
    assert np.sqrt(np.mean(noise)) == pytest.approx(predicted, rel=0.15)
    floor_db = _c2_floor_db(sc.rate_hz, sc.f_fr_hz)
    assert 6.0 < floor_db < 7.0
    assert _c2_rms(floor_db + 0.3)[1] <= 0.01
    with pytest.raises(shaker.NoTone, match="under the floor"):
        _c2_rms(floor_db - 0.3)


@pytest.mark.slow
@settings(max_examples=5, deadline=None)
@given(snr_db=st.floats(0.0, 40.0), rate=st.sampled_from([44100.0, 48000.0]), polarity=st.sampled_from([1, -1]),
       seed=st.integers(0, 999))
def test_c2_holds_its_target_or_refuses_under_the_floor(snr_db, rate, polarity, seed):
    try:
        tone, rms = _c2_rms(snr_db, seed=seed, rate_hz=rate, polarity=polarity)
    except shaker.NoTone as exc:
        msg = str(exc)
        assert "\n" not in msg and "measured SNR" in msg and "floor" in msg
        measured = float(msg.split("measured SNR ")[1].split(" dB")[0])
        floor = float(msg.split("floor of ")[1].split(" dB")[0])  # both to 0.1 dB
        assert measured == pytest.approx(snr_db, abs=0.5) and measured <= floor
        assert snr_db < _c2_floor_db(rate) + 0.2  # the measured SNR is the true one within 0.1 dB
        return
    assert rms <= 0.01
    assert tone.snr_db >= tone.floor_snr_db
