"""``harness table2``: the paper's Table 2 (distribution of C1 error scores) from scores.json or submissions."""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.commands.score import DEFAULT_EDGES_PCT, add_basis_arguments, options_from, parse_edges, print_note
from harness.errors import HarnessError

HELP = "the paper's Table 2 (how many C1 contributions per band of E) from results/scores.json or a submissions folder"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("source", nargs="?", default="results/scores.json", metavar="SOURCE",
                        help="a scores.json, a folder holding one, or a folder of team folders to score "
                             "(default results/scores.json)")
    parser.add_argument("--edges", type=parse_edges, default=DEFAULT_EDGES_PCT, metavar="A,B,C",
                        help="band edges in %% (default 2,10,50, the paper's)")
    parser.add_argument("--format", choices=("text", "markdown", "both"), default="text",
                        help="text (the paper's layout), markdown, or both (default text)")
    parser.add_argument("--include-baselines", action="store_true",
                        help="count the organisers' baselines too (default: contestants only, as the paper)")
    add_basis_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from harness import api, table2
    from harness.evaluate import score_submissions
    from harness.scorer import resolve_bases

    source = Path(args.source)
    if source.is_file() or (source / "scores.json").is_file():
        records = table2.load_scores(source)
    elif source.is_dir():
        bases = resolve_bases(args.references, args.contest)
        for note in bases.notes:
            print_note(note)
        records = [r.to_json() for r in score_submissions([source], bases.references, bases.truth, options_from(args))]
    else:
        raise HarnessError("no such file or folder", path=source, hint="run `harness score SUBMISSIONS` first")
    for fmt in {"text": ["plain"], "markdown": ["github"], "both": ["plain", "github"]}[args.format]:
        print(api.render_table2(records, fmt, edges_pct=args.edges, include_baselines=args.include_baselines))
    return 0
