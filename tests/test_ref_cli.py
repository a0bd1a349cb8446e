"""``harness references``: the command, its files, and its one-line errors."""

import json

import numpy as np
import pytest
import soundfile as sf
from harness_cli import run_harness

from harness import cli
from harness.conventions import mean_speed_over_frames_hz
from harness.references import scenarios

KNOTS = ((0.0, 0.0), (0.5, 0.0), (2.0, -6.0), (4.0, -6.0), (6.0, -12.0), (7.5, -12.0), (9.0, 0.0), (10.0, 0.0))
SHAKER = ((0.0, 60.0), (2.0, 60.0), (3.0, 58.6), (6.0, 58.6), (7.5, 55.0), (10.0, 55.0))


def _harness(*args, capsys, cwd=None):
    """``harness references ARGS``: in this process with ``capsys``, else as a subprocess (``capsys=None``)."""
    return run_harness("references", *args, cwd=cwd, capsys=capsys)


@pytest.fixture(scope="module")
def wavs(tmp_path_factory):
    d = tmp_path_factory.mktemp("wavs")
    sc1 = scenarios.c1_scenario(knots=KNOTS, seed=1)
    sc2 = scenarios.c2_scenario(knots=SHAKER, seed=1)
    sf.write(d / "c1.wav", sc1.samples, int(sc1.rate_hz))
    sf.write(d / "c2.wav", sc2.samples, int(sc2.rate_hz))
    return d, sc1, sc2


def _read_csv(path):
    return np.loadtxt(path, delimiter=",", skiprows=1)


def test_c1_and_c2_direct_forms(wavs, tmp_path, capsys):
    d, sc1, sc2 = wavs
    out = tmp_path / "refs"
    p = _harness("c1", d / "c1.wav", "--marks", 36, "--audio-lag-ms", 127, "--fps", 30, "-o", out, capsys=capsys)
    assert p.returncode == 0, p.stderr
    assert "C1:" in p.stdout
    p = _harness("c2", d / "c2.wav", "--audio-lag-ms", 127, "--fps", 30, "-o", out, capsys=capsys)
    assert p.returncode == 0, p.stderr
    for name in ("C1_ias.csv", "C1_ias.png", "C2_shaker.csv", "C2_shaker.png", "C2_modes.json", "meta.json"):
        assert (out / name).is_file(), name
    assert (out / "C1_ias.csv").read_text().startswith("t,ias_hz\n")
    c1 = _read_csv(out / "C1_ias.csv")
    assert np.allclose(c1[:, 0], np.arange(len(c1)) / 30, atol=1e-6)
    assert len(c1) == int((10.0 - 0.127) * 30) + 1  # from t = 0 to the end of the usable audio
    truth = np.abs(mean_speed_over_frames_hz(sc1.law_video, c1[:, 0], 30.0))
    assert scenarios.e_score(c1[:, 1], truth) < 1e-6
    c2 = _read_csv(out / "C2_shaker.csv")
    j = np.round(c2[:, 0] * 30).astype(int)
    assert np.sqrt(np.mean((c2[:, 1] - sc2.truth_f_hz[j]) ** 2)) < 0.01
    meta = json.loads((out / "meta.json").read_text())
    assert set(meta) >= {"harness_version", "c1", "c2"}  # the second command kept the first one's record
    m = meta["c1"]
    assert m["audio_lag_s"] == pytest.approx(0.127) and m["marks"] == 36 and len(m["source_sha256"]) == 64
    assert len(m["geometry"]["mark_widths_rev"]) == 36
    assert sum(m["geometry"]["mark_widths_rev"]) == pytest.approx(1.0)
    assert m["geometry"]["spurious_edges_removed"] == 0    # a clean track: docs/references.md names this field
    assert not [f for f in out.iterdir() if f.name.startswith(".")]  # no staging left behind


def _contest(d, root, c1_lag_s=0.1):
    (root / "videos").mkdir(parents=True)
    for n in ("c1", "c2"):
        (root / "videos" / f"{n}.wav").write_bytes((d / f"{n}.wav").read_bytes())
    (root / "contest.toml").write_text(
        f'[contest]\nname = "t"\n\n[c1]\nvideo = "videos/c1.wav"\nf_fr_hz = 30.0\naudio_lag_s = {c1_lag_s}\n'
        'zebra_marks = 36\n\n[c2]\nvideo = "videos/c2.wav"\nf_fr_hz = 30.0\naudio_lag_s = 0.1\n'
        'modes_hz = { direct = 58.6, shadow = 55.0 }\n')
    return root


def _candidate(path, column, t, values, noise=0.0, seed=0):
    v = values * (1 + noise * np.random.default_rng(seed).standard_normal(values.size))
    path.write_text(f"t,{column}\n" + "".join(f"{a:.6f},{b:.6f}\n" for a, b in zip(t, v)))
    return path


def test_contest_form_with_auto_lag(wavs, tmp_path, capsys):
    d, sc1, _ = wavs
    root = _contest(d, tmp_path / "contest")
    # signed, as the baselines write it (the fan turns at negative speed): compared on its magnitude
    cand = _candidate(tmp_path / "solver.csv", "ias_hz", sc1.t_frames_s, -sc1.truth_ias_hz, noise=0.005)
    p = _harness(root, "--only", "c1", "--audio-lag-ms", "auto", "--candidates", cand, capsys=capsys)
    assert p.returncode == 0, p.stderr
    meta = json.loads((root / "references" / "meta.json").read_text())["c1"]
    assert meta["lag"]["source"] == "auto"
    assert abs(meta["audio_lag_s"] - 0.127) < 0.003
    assert meta["lag"]["difference_s"] == pytest.approx(meta["audio_lag_s"] - 0.1)
    assert "configured 100.0 ms" in p.stdout
    p = _harness(root, "--only", "c2", capsys=capsys)
    assert p.returncode == 0, p.stderr
    modes = json.loads((root / "references" / "C2_modes.json").read_text())
    assert modes["declared"] and modes["modes_hz"] == {"direct": 58.6, "shadow": 55.0}
    assert json.loads((root / "references" / "meta.json").read_text())["c2"]["lag"]["source"] == "configured"


def test_contest_auto_lag_routes_each_output_to_its_challenge(wavs, tmp_path, capsys):
    d, sc1, sc2 = wavs
    root = _contest(d, tmp_path / "contest")
    c1 = _candidate(tmp_path / "cand0.csv", "ias_hz", sc1.t_frames_s, sc1.truth_ias_hz, noise=0.005)
    c2 = _candidate(tmp_path / "cand1.csv", "f_hz", sc2.t_frames_s, sc2.truth_f_hz)
    p = _harness(root, "--audio-lag-ms", "auto", "--candidates", c1, c2, capsys=capsys)
    assert p.returncode == 0, p.stderr
    meta = json.loads((root / "references" / "meta.json").read_text())
    for name in ("c1", "c2"):
        assert meta[name]["lag"]["source"] == "auto"
        assert [q["file"] for q in meta[name]["lag"]["per_candidate"]] == [str(c1 if name == "c1" else c2)]
        assert abs(meta[name]["audio_lag_s"] - 0.127) < 0.002
    assert "C2: " in p.stdout and "+/- 0.50 ms (auto" in p.stdout  # the exact truth: the floor, two digits


def test_contest_auto_lag_without_an_output_for_a_challenge_keeps_its_configured_lag(wavs, tmp_path, capsys):
    d, sc1, _ = wavs
    root = _contest(d, tmp_path / "contest")
    c1 = _candidate(tmp_path / "cand0.csv", "ias_hz", sc1.t_frames_s, sc1.truth_ias_hz, noise=0.005)
    p = _harness(root, "--audio-lag-ms", "auto", "--candidates", c1, capsys=capsys)
    assert p.returncode == 0, p.stderr
    c2_line = next(x for x in p.stdout.splitlines() if x.startswith("C2:"))
    assert "lag 100.0 ms (configured; auto needs a t,f_hz output among --candidates)" in c2_line
    meta = json.loads((root / "references" / "meta.json").read_text())
    assert meta["c2"]["audio_lag_s"] == pytest.approx(0.1) and meta["c2"]["lag"]["source"] == "configured"
    assert meta["c1"]["lag"]["source"] == "auto"


@pytest.mark.parametrize("noise, extra, words", [
    (0.0, ["--lag-search-ms", "50"], "is on the search edge (+/-50 ms)"),  # the lag is 127 ms
    (0.05, [], "an uncertainty over 50 ms"),  # 3 Hz of noise on a sweep of 5 Hz
])
def test_an_unusable_automatic_lag_stops_with_nothing_written(wavs, tmp_path, capsys, noise, extra, words):
    d, _, sc2 = wavs
    root = _contest(d, tmp_path / "contest")
    cand = _candidate(tmp_path / "cand.csv", "f_hz", sc2.t_frames_s, sc2.truth_f_hz, noise=noise)
    p = _harness(root, "--audio-lag-ms", "auto", "--candidates", cand, *extra, capsys=capsys)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert words in p.stderr and "c2.wav" in p.stderr and "--candidates" in p.stderr
    assert not (root / "references").exists()


@pytest.mark.parametrize("form, header, words", [
    ("c2", "t,ias_hz", "no columns t and f_hz in this solver output (its columns: t,ias_hz); this is a C1 output"),
    ("contest", "t,x_hz", "either ias_hz (C1) or f_hz (C2), this one has columns t,x_hz"),
    ("contest", "", "columns (none)"),
])
def test_a_candidate_without_its_column_is_refused(wavs, tmp_path, capsys, form, header, words):
    d, _, sc2 = wavs
    root = _contest(d, tmp_path / "contest")
    cand = tmp_path / "cand.csv"
    cand.write_text(header + "\n" + "".join(f"{t:.6f},{f:.6f}\n" for t, f in zip(sc2.t_frames_s, sc2.truth_f_hz)))
    target = ["c2", d / "c2.wav", "--fps", 30] if form == "c2" else [root]
    out = tmp_path / "out"
    p = _harness(*target, "--audio-lag-ms", "auto", "--candidates", cand, "-o", out, capsys=capsys)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert words in p.stderr and "cand.csv" in p.stderr
    assert not out.exists()


def _bad_inputs(tmp_path):
    rate = 48000
    sf.write(tmp_path / "silent.wav", np.zeros(rate * 3, np.float32), rate)
    sf.write(tmp_path / "noise.wav", (0.1 * np.random.default_rng(0).standard_normal(rate * 3)).astype(np.float32),
             rate)
    short = scenarios.c1_scenario(knots=((0.0, 0.0), (0.2, 0.0), (0.7, 2.0), (1.2, 0.0), (2.0, 0.0)))
    sf.write(tmp_path / "short.wav", short.samples, rate)
    ok = scenarios.c1_scenario(knots=((0.0, 0.0), (0.3, 0.0), (1.0, -8.0), (2.5, -8.0), (3.0, 0.0)))
    sf.write(tmp_path / "ok.wav", ok.samples, rate)
    broken = ok.samples.astype(np.float32)
    broken[1000] = np.inf
    sf.write(tmp_path / "inf.wav", broken, rate, subtype="FLOAT")


@pytest.mark.parametrize("args, words", [
    (["c1", "silent.wav", "--marks", "36", "--audio-lag-ms", "127", "--fps", "30"], "silent"),
    (["c1", "noise.wav", "--marks", "36", "--audio-lag-ms", "127", "--fps", "30"], "no TTL edges"),
    (["c1", "short.wav", "--marks", "36", "--audio-lag-ms", "127", "--fps", "30"], "under two revolutions"),
    (["c1", "ok.wav", "--marks", "35", "--audio-lag-ms", "127", "--fps", "30"], "does not repeat"),
    (["c1", "ok.wav", "--marks", "36", "--audio-lag-ms", "5000", "--fps", "30"], "beyond the recording"),
    (["c1", "ok.wav", "--marks", "36", "--audio-lag-ms", "127"], "--fps"),
    (["c1", "missing.wav", "--marks", "36", "--audio-lag-ms", "127", "--fps", "30"], "no such file"),
    (["c2", "silent.wav", "--audio-lag-ms", "127", "--fps", "30"], "silent"),
    (["c2", "noise.wav", "--audio-lag-ms", "127", "--fps", "30"], "no function-generator sine"),
    (["c2", "ok.wav", "--audio-lag-ms", "127", "--fps", "30"], "a TTL or square wave, not a sine"),  # a C1 track
    (["c1", "ok.wav", "--marks", "36", "--audio-lag-ms", "auto", "--fps", "30"], "--candidates"),
    (["c1", "ok.wav", "--marks", "36", "--audio-lag-ms", "127", "--fps", "nan"], "--fps must be a frame rate"),
    (["c1", "ok.wav", "--marks", "36", "--audio-lag-ms", "127", "--fps", "1e9"], "--fps must be a frame rate"),
    (["c1", "ok.wav", "--marks", "0", "--audio-lag-ms", "127", "--fps", "30"], "--marks must be a count of 2"),
    (["c1", "ok.wav", "--marks", "99999999999999999999", "--audio-lag-ms", "127", "--fps", "30"], "--marks must"),
    (["c1", "ok.wav", "--marks", "36", "--audio-lag-ms", "127", "--fps", "30", "--still-gap-s", "inf"],
     "--still-gap-s must be a positive"),
    (["c1", "inf.wav", "--marks", "36", "--audio-lag-ms", "127", "--fps", "30"], "1 non-finite samples"),
    (["c2", "inf.wav", "--audio-lag-ms", "127", "--fps", "30"], "1 non-finite samples"),  # no warnings first
])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, monkeypatch, args, words):
    _bad_inputs(tmp_path)
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    rc = cli.main(["references", *args, "-o", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert "\n" not in err and words in err and args[1] in err
    assert not out.exists() or not any(out.iterdir())


def test_bad_input_through_a_subprocess(tmp_path):
    _bad_inputs(tmp_path)
    p = _harness("c1", tmp_path / "noise.wav", "--marks", 36, "--audio-lag-ms", 127, "--fps", 30, "-o", tmp_path / "o",
                 capsys=None)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "noise.wav" in p.stderr
    assert not (tmp_path / "o").exists()
