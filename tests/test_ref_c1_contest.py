"""C1 reference of the synthetic SURVISHNO contest (scale 0.1: the full 40.5-s soundtrack) against its truth."""

import json

import numpy as np
import pytest
from harness_cli import run_harness

pytestmark = pytest.mark.slow  # a 40.5 s C1 video to synthesise and its reference


@pytest.fixture(scope="module")
def contest(tmp_path_factory):
    root = tmp_path_factory.mktemp("c1") / "contest"
    p = run_harness("synth", root, "--preset", "survishno2019", "--scale", 0.1, "--challenge", "c1")
    assert p.returncode == 0, p.stderr
    p = run_harness("references", "c1", root / "videos" / "C1.mp4", "--marks", 36, "--audio-lag-ms", 127,
                    "-o", root / "references")
    assert p.returncode == 0, p.stderr
    return root


def test_mark_widths_match_the_tape(contest):
    geo = json.loads((contest / "references" / "meta.json").read_text())["c1"]["geometry"]
    truth = np.array(json.loads((contest / "truth" / "C1_params.json").read_text())["zebra_mark_widths_rev"])
    w = np.array(geo["mark_widths_rev"])
    err = min(np.max(np.abs(np.roll(t, s) - w)) for t in (truth, truth[::-1]) for s in range(truth.size))
    assert err * truth.size < 0.005  # in marks; measured 0.0019 (the odd mark split in two: 0.15)
    assert w[geo["odd_mark_stripe"] // 2] == pytest.approx(truth.min(), rel=0.005)
