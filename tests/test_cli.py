"""The command-line boundary: user errors become one line and exit code 2.

One test starts the real ``python -m harness``; the others call the same ``main`` in this process (a subprocess
spends over a second starting).
"""

import pytest
from harness_cli import run_harness

from harness.cli import main
from harness.errors import HarnessError


#: What starting ``harness`` must not import: building the parser of every command is all it does before the
#: command runs, and each of these costs 0.1-1.5 s (a second and more on every subprocess of the tests).
HEAVY = ("scipy", "matplotlib", "cv2", "av", "pandas")


def test_version_runs_as_a_real_subprocess_and_imports_nothing_heavy():
    out = run_harness("--version", check=True, env={"PYTHONPROFILEIMPORTTIME": "1"})
    assert out.stdout.startswith("harness ")
    imported = {line.rsplit("|", 1)[-1].strip().split(".")[0] for line in out.stderr.splitlines()
                if line.startswith("import time:")}
    assert "harness" in imported and "argparse" in imported  # the list is read right
    assert sorted(imported & set(HEAVY)) == []


@pytest.mark.parametrize("argv, words", [
    (["no-such-command"], "invalid choice: 'no-such-command'"),
    ([], "required: COMMAND"),
    (["references", "c1", "x.wav", "--marks", "36.5"], "argument --marks: invalid int value: '36.5'"),
    (["references", "c1", "x.wav", "--audio-lag-ms", "abc"], "not 'abc'"),
])
def test_a_usage_error_is_one_line_exit_2(capsys, argv, words):
    """argparse prints the usage before its error; the harness' errors are one line, pointing to --help."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and "--help)" in err and "usage:" not in err


def test_harness_error_is_one_line():
    err = HarnessError("no audio\nstream", path="a.mp4", hint="use the original video")
    assert err.one_line() == "a.mp4: no audio stream; use the original video"
    assert "\n" not in str(err)


@pytest.mark.parametrize("out", ["file", "file/sub"])
def test_an_output_folder_that_is_a_file_is_one_line_and_exit_2(tmp_path, capsys, out):
    (tmp_path / "file").write_text("not a folder\n")
    proc = run_harness("synth", tmp_path / out, "--preset", "tiny", capsys=capsys)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"harness synth: error: {tmp_path / out}: "), lines
    assert (tmp_path / "file").read_text() == "not a folder\n"


@pytest.mark.parametrize("command", ["synth", "demo"])
@pytest.mark.parametrize("bad", [["--scale", "-1"], ["--scale", "0.001"], ["--seed", "-5"]])
def test_synthesis_arguments_it_cannot_honour_are_one_line(tmp_path, capsys, command, bad):
    proc = run_harness(command, tmp_path / "out", *bad, capsys=capsys)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and bad[0] in proc.stderr
    assert not (tmp_path / "out").exists()


def test_synthesis_duration_must_be_positive(tmp_path, capsys):
    proc = run_harness("synth", tmp_path / "out", "--duration-s", "0", capsys=capsys)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "--duration-s" in proc.stderr
