"""``harness rank RESULTS... --out DIR``: rank teams over several cases (scores.json files or a sweep.csv)."""

from __future__ import annotations

import argparse

from harness.commands.score import DEFAULT_SAMPLES, DEFAULT_SEED

HELP = "rank teams over several cases (scores.json files or a sweep.csv): three schemes, their agreement, a bootstrap"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("results", nargs="+", metavar="RESULTS",
                        help="scores.json files (or folders holding one), one case each, or a long-format CSV "
                             "(cell_id, entrant, challenge, status, metric columns) such as sweep.csv")
    parser.add_argument("--out", metavar="DIR", required=True, help="folder for ranking.json and ranking.md")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, metavar="N",
                        help=f"seed of the bootstrap over cases (default {DEFAULT_SEED})")
    parser.add_argument("--bootstrap", type=int, default=DEFAULT_SAMPLES, metavar="N",
                        help=f"bootstrap resamples of the cases (default {DEFAULT_SAMPLES})")
    parser.add_argument("--metric", metavar="COL", default=None,
                        help="the column to rank by, smaller first (default: per challenge, the first of its "
                             "case metrics present, e.g. e_vs_truth, e_vs_reference for C1)")


def run(args: argparse.Namespace) -> int:
    from harness import api

    result = api.rank(args.results, args.out, seed=args.seed, samples=args.bootstrap, metric=args.metric)
    print(result.text, end="")
    print(f"ranking: ranking.json, ranking.md in {args.out}/")
    return 0
