"""``harness submissions add``: hostile archives are refused whole, with one line, writing nothing; good ones round-trip.

Every archive is built here with :mod:`zipfile` / :mod:`tarfile` (the bombs
streaming: the 1 GiB of zeros is never in memory nor on disk uncompressed).
"""

from __future__ import annotations

import gzip
import io
import lzma
import os
import stat
import tarfile
import zipfile
from pathlib import Path

import pytest
from harness_cli import run_harness

from harness import safe_files
from harness.intake import add_submission
from harness.submissions import load_team, team_folders

GOOD = {"C1.csv": b"t,ias_hz\n0,9.5\n0.0333333,9.6\n", "team.toml": b'name = "The Zebras"\n',
        "notes/method.md": "d\u00e9tails\n".encode()}


def _zip(path: Path, members: list[tuple[zipfile.ZipInfo | str, bytes]]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for info, data in members:
            zf.writestr(info, data)
    return path


def _tar(path: Path, members: list[tuple[tarfile.TarInfo, bytes]], mode: str = "w", **kw) -> Path:
    with tarfile.open(path, mode, **kw) as tar:
        for info, data in members:
            info.size = len(data) if info.isreg() else 0
            tar.addfile(info, io.BytesIO(data) if info.isreg() else None)
    return path


def _member(name: str, kind: bytes = tarfile.REGTYPE, **attrs) -> tarfile.TarInfo:
    info = tarfile.TarInfo(name)
    info.type = kind
    for k, v in attrs.items():
        setattr(info, k, v)
    return info


def _zip_link(name: str, target: str) -> tuple[zipfile.ZipInfo, bytes]:
    info = zipfile.ZipInfo(name)
    info.create_system = 3
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    return info, target.encode()


def _good_members() -> list[tuple[str, bytes]]:
    return [("C1.csv", GOOD["C1.csv"])]


def zip_absolute(tmp):
    return _zip(tmp / "a.zip", [*_good_members(), ("/etc/cron.d/evil", b"x")]), "/etc/cron.d/evil: an absolute path"


def zip_dotdot(tmp):
    return _zip(tmp / "a.zip", [*_good_members(), ("../../evil.csv", b"x")]), \
        "../../evil.csv: a path going up out of the folder (..)"


def tar_dotdot(tmp):
    return _tar(tmp / "a.tar", [(_member("C1.csv"), GOOD["C1.csv"]), (_member("c1/../../x"), b"x")]), \
        "c1/../../x: a path going up out of the folder (..)"


def zip_symlink(tmp):
    return _zip(tmp / "a.zip", [_zip_link("C1.csv", "/etc/passwd")]), "member C1.csv: a symbolic link"


def tar_symlink(tmp):
    return _tar(tmp / "a.tar.gz", [(_member("C2.json", tarfile.SYMTYPE, linkname="/etc/passwd"), b"")], "w:gz"), \
        "member C2.json: a symbolic link"


def tar_hardlink(tmp):
    return _tar(tmp / "a.tar", [(_member("C1.csv"), GOOD["C1.csv"]),
                                (_member("copy.csv", tarfile.LNKTYPE, linkname="C1.csv"), b"")]), \
        "member copy.csv: a hard link"


def tar_device(tmp):
    # tarfile writes a character-device member without root; /dev/null's numbers
    return _tar(tmp / "a.tar.xz", [(_member("C1.csv", tarfile.CHRTYPE, devmajor=1, devminor=3), b"")], "w:xz"), \
        "member C1.csv: a device file"


def tar_fifo(tmp):
    return _tar(tmp / "a.tar", [(_member("C1.csv", tarfile.FIFOTYPE), b"")]), "member C1.csv: a FIFO"


def tar_bomb(tmp):
    """A tar.xz holding one 1 GiB file of zeros, a few hundred kB: its xz streams, each 1 MiB of zeros, repeated."""
    gib, chunk = 2**30, 2**20
    header = _member("C1.csv", size=gib).tobuf(tarfile.GNU_FORMAT)
    zeros = lzma.compress(bytes(chunk))
    path = tmp / "bomb.tar.xz"
    with open(path, "wb") as f:
        f.write(lzma.compress(header))
        for _ in range(gib // chunk):
            f.write(zeros)  # xz readers join concatenated streams
        f.write(lzma.compress(bytes(2 * tarfile.BLOCKSIZE)))
    assert path.stat().st_size < 2**20
    return path, "member C1.csv: more than 512 MiB in all (this file is 1024.0 MiB)"


def zip_ratio(tmp):
    """20 MiB of zeros deflated to ~20 kB: under the size cap, over the expansion ratio."""
    path = tmp / "ratio.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf, zf.open("C1.csv", "w") as f:
        for _ in range(20):
            f.write(bytes(2**20))
    return path, "unpacks to more than 200 times the archive's size"


def tar_many(tmp):
    """100 000 empty members: one ustar header made by tarfile, copied with each name and its checksum mended."""
    template = bytearray(_member("f000000").tobuf(tarfile.USTAR_FORMAT))
    digits = sum(b"000000")
    checksum = int(template[148:154], 8) - digits
    path = tmp / "many.tar.gz"
    with gzip.open(path, "wb", compresslevel=1) as f:
        for i in range(100_000):
            name = b"%06d" % i
            template[1:7] = name
            template[148:156] = b"%06o\0 " % (checksum + sum(name))
            f.write(template)
        f.write(bytes(2 * tarfile.BLOCKSIZE))
    return path, "member f010000: more than 10000 files and folders"


def zip_many(tmp):
    """The same rule counts a zip's members (with a small cap here: zipfile reads a zip's whole directory)."""
    return _zip(tmp / "many.zip", [(f"f{i}", b"") for i in range(60)]), "member f50: more than 50 files and folders"


def tar_non_utf8(tmp):
    name = os.fsdecode(b"caf\xe9.csv")
    return _tar(tmp / "a.tar", [(_member(name), b"x")], format=tarfile.GNU_FORMAT,
                encoding="utf-8", errors="surrogateescape"), "member caf\\xe9.csv: the name is not valid UTF-8"


def zip_non_utf8(tmp):
    path = _zip(tmp / "a.zip", [("cafX.csv", b"x")])
    path.write_bytes(path.read_bytes().replace(b"cafX.csv", b"caf\xe9.csv"))  # raw Latin-1 bytes, no UTF-8 flag
    return path, "member caf\\xe9.csv: the name is not valid UTF-8"


def zip_twice(tmp):
    with pytest.warns(UserWarning, match="Duplicate name"):
        path = _zip(tmp / "a.zip", [("C1.csv", b"a"), ("C1.csv", b"b")])
    return path, "member C1.csv: appears twice in the archive"


HOSTILE = [zip_absolute, zip_dotdot, tar_dotdot, zip_symlink, tar_symlink, tar_hardlink, tar_device, tar_fifo,
           tar_bomb, zip_ratio, tar_many, zip_many, tar_non_utf8, zip_non_utf8, zip_twice]


def _tree(folder: Path) -> dict[str, bytes | None]:
    """Every path under ``folder`` (links not followed) -> its bytes (None for a folder)."""
    out = {}
    for top, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(top, name)
            out[str(p.relative_to(folder))] = None if p.is_dir() else p.read_bytes()
    return out


@pytest.mark.parametrize("build", [pytest.param(b, id=b.__name__, marks=[pytest.mark.slow] if b is tar_many else [])
                                   for b in HOSTILE])
def test_a_hostile_upload_is_refused_with_one_line_and_nothing_is_written(tmp_path, build, capsys):
    archive, expected = build(tmp_path)
    limits = ["--max-entries", "50"] if build is zip_many else []
    subs = tmp_path / "submissions"
    (subs / "team").mkdir(parents=True)
    (subs / "team" / "C1.csv").write_bytes(GOOD["C1.csv"])  # the earlier submission, to be kept as it is
    before = _tree(subs)
    done = run_harness("submissions", "add", archive, "--team", "team", "--into", subs, *limits, cwd=tmp_path,
                       capsys=capsys)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and done.stderr.startswith(f"harness submissions: error: {archive}: ")
    assert expected in done.stderr and "nothing was written" in done.stderr
    assert _tree(subs) == before
    assert not done.stdout


def test_nothing_is_created_for_a_refused_upload(tmp_path):
    archive, _ = zip_symlink(tmp_path)
    with pytest.raises(Exception, match="a symbolic link"):
        add_submission(archive, "team", into=tmp_path / "submissions")
    assert not (tmp_path / "submissions").exists()


def _good_zip(path: Path, wrap: str = "") -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in GOOD.items():
            zf.writestr(wrap + name, data)
        solver = zipfile.ZipInfo(wrap + "solve.sh")
        solver.create_system, solver.external_attr = 3, (stat.S_IFREG | 0o755) << 16
        zf.writestr(solver, b"#!/bin/sh\n")
    return path


def _good_tar(path: Path, mode: str) -> Path:
    members = [(_member(name, mode=0o644), data) for name, data in GOOD.items()]
    return _tar(path, [(_member("notes", tarfile.DIRTYPE, mode=0o755), b""), *members,
                       (_member("solve.sh", mode=0o755), b"#!/bin/sh\n")], mode)


@pytest.mark.parametrize("kind", ["zip", "zipped folder", "tar", "tar.gz", "tar.xz", "folder"])
def test_a_good_upload_round_trips_and_is_scored_as_sent(tmp_path, kind):
    if kind == "folder":
        source = tmp_path / "upload"
        for name, data in GOOD.items():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            (source / name).write_bytes(data)
        (source / "solve.sh").write_bytes(b"#!/bin/sh\n")
        (source / "solve.sh").chmod(0o755)
    elif kind.startswith("zip"):
        source = _good_zip(tmp_path / "up.zip", "team-a/" if kind == "zipped folder" else "")
    else:
        source = _good_tar(tmp_path / f"up.{kind}", {"tar": "w", "tar.gz": "w:gz", "tar.xz": "w:xz"}[kind])
    added = add_submission(source, "team-a", into=tmp_path / "submissions")
    expected = {**GOOD, "solve.sh": b"#!/bin/sh\n"}
    tree = _tree(added.path)
    assert {k: v for k, v in tree.items() if v is not None} == expected and tree["notes"] is None
    assert os.stat(added.path / "solve.sh").st_mode & stat.S_IXUSR  # a command submission's script stays runnable
    assert not os.stat(added.path / "C1.csv").st_mode & stat.S_IXUSR
    assert (added.files, added.total_bytes, added.previous) == (4, sum(map(len, expected.values())), None)
    entry = load_team(added.path)
    assert entry.name == "The Zebras" and "c1" in entry.results and not entry.rejected
    assert sorted(p.name for p in added.path.parent.iterdir()) == ["team-a"]  # no staging left behind


def test_a_second_upload_replaces_the_first_and_keeps_it_in_history(tmp_path, capsys):
    subs = tmp_path / "submissions"
    first = _good_zip(tmp_path / "first.zip")
    second = _zip(tmp_path / "second.zip", [("C2.json", b'{"modes_hz": {"direct": 58.6, "shadow": 55.0}}')])
    run_harness("submissions", "add", first, "--team", "team-a", "--into", subs, cwd=tmp_path, capsys=capsys,
                check=True)
    done = run_harness("submissions", "add", second, "--team", "team-a", "--into", subs, cwd=tmp_path,
                       capsys=capsys, check=True)
    kept = list((subs / ".history" / "team-a").iterdir())
    assert len(kept) == 1 and f"kept in {kept[0]}" in done.stdout
    assert _tree(subs / "team-a") == {"C2.json": b'{"modes_hz": {"direct": 58.6, "shadow": 55.0}}'}
    assert {k: v for k, v in _tree(kept[0]).items() if v is not None} == {**GOOD, "solve.sh": b"#!/bin/sh\n"}
    assert sorted(p.name for p in subs.iterdir()) == [".history", "team-a"]
    assert team_folders([subs]) == [subs / "team-a"]  # the history is never a team


@pytest.mark.parametrize("name", ["", ".hidden", "_template", "a/b", "..", " spaced", "tab\there",
                                  os.fsdecode(b"caf\xe9"), "x" * 101])
def test_a_bad_team_name_is_refused(tmp_path, name, capsys):
    source = _good_zip(tmp_path / "up.zip")
    done = run_harness("submissions", "add", source, "--team", name, "--into", tmp_path / "s", cwd=tmp_path,
                       capsys=capsys)
    assert done.returncode == 2 and "team name" in done.stderr and done.stderr.count("\n") == 1
    assert not (tmp_path / "s").exists()


def test_a_folder_upload_is_checked_by_the_scorer_s_own_rule(tmp_path):
    source = tmp_path / "upload"
    source.mkdir()
    (source / "C1.csv").write_bytes(GOOD["C1.csv"])
    os.link(source / "C1.csv", tmp_path / "elsewhere.csv")
    with pytest.raises(Exception, match="upload: member C1.csv: a hard link") as info:
        add_submission(source, "team-a", into=tmp_path / "submissions")
    with pytest.raises(safe_files.Unsafe) as direct:
        safe_files.check_folder(source)
    assert f"member {direct.value.message}; {direct.value.hint}" in str(info.value)
    assert load_team(source).rejected["c1"].startswith(str(direct.value))


@pytest.mark.parametrize("cut", ["header", "data"])
def test_a_truncated_archive_is_one_line_and_writes_nothing(tmp_path, cut, capsys):
    whole = _good_tar(tmp_path / "up.tar.xz", "w:xz").read_bytes()
    (tmp_path / "cut.tar.xz").write_bytes(whole[:40] if cut == "header" else whole[:len(whole) // 2])
    done = run_harness("submissions", "add", tmp_path / "cut.tar.xz", "--team", "t", "--into", tmp_path / "s",
                       cwd=tmp_path, capsys=capsys)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "cut.tar.xz: " in done.stderr
    assert not (tmp_path / "s" / "t").exists()
