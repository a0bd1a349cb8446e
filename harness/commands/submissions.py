"""``harness submissions add``: take a team's upload (an archive or a folder) into ``submissions/NAME/``, safely."""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.safe_files import MAX_ENTRIES, MAX_TOTAL_BYTES

HELP = "take a team's upload in: `harness submissions add ARCHIVE_OR_FOLDER --team NAME` (docs/submission-format.md)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions = parser.add_subparsers(dest="action", metavar="ACTION")
    actions.required = True
    add = actions.add_parser("add", help="check an upload whole, then make it submissions/NAME/ (the earlier one "
                                         "kept in submissions/.history/NAME/)",
                             description="Check every member of a team's zip, tar, tar.gz, tar.xz or folder (regular "
                                         "files and folders only, no link, no .., UTF-8 names, size caps), then "
                                         "write it as submissions/NAME/ in one step. Nothing is written if one "
                                         "member is refused.")
    add.add_argument("source", metavar="ARCHIVE_OR_FOLDER", type=Path, help="the team's upload")
    add.add_argument("--team", required=True, metavar="NAME",
                     help="the team's folder name (one name, printable, not starting with . or _)")
    add.add_argument("--into", type=Path, default=Path("submissions"), metavar="DIR",
                     help="the submissions folder (default submissions/)")
    add.add_argument("--max-entries", type=int, default=MAX_ENTRIES, metavar="N",
                     help=f"most files and folders the upload may hold (default {MAX_ENTRIES})")
    add.add_argument("--max-mib", type=float, default=MAX_TOTAL_BYTES / 2**20, metavar="MIB",
                     help=f"most MiB its files may hold in all (default {MAX_TOTAL_BYTES // 2**20})")


def run(args: argparse.Namespace) -> int:
    from harness import api

    added = api.add_submission(args.source, args.team, into=args.into, max_entries=args.max_entries,
                               max_total_bytes=int(args.max_mib * 2**20))
    files = f"{added.files} file{'' if added.files == 1 else 's'}"
    kept = f"; the earlier submission is kept in {added.previous}" if added.previous else ""
    print(f"{added.path}: {files}, {added.total_bytes / 2**20:.2f} MiB from the {added.kind} "
          f"{args.source}{kept}")
    return 0
