"""`granstab reproduce` on the command line: its help and its options."""

from __future__ import annotations

import sys

from .pipeline import reproduce
from .presets import FULL_TIME_ESTIMATE

HELP = f"""Regenerate the paper's Figs. 1-12 as PNG files plus DIR/report.md (what the
paper shows, what this run measured, the figure embedded). Intermediate data
(AQS run files aqs_*.h5, trajectories traj_*.h5, scans scan_*.h5,
dynamics.h5, laws.h5, spiral.extxyz for OVITO) are written into DIR, so that
--from-existing redraws the figures without recomputing. --quick: small
scenes (N = 10-64), a few minutes. Default (full): the paper's N = 500 (mu = 10 and 0.5), 100 AQS steps
each, 10 AQS steps at N = 1000 (Fig. 4's events), long Newtonian dynamics: {FULL_TIME_ESTIMATE} (the main scene's AQS run
alone, bracketing ~50 events per step, is about 1 h of it; a --quick run measures
again and writes the estimate into its report). Seeds are fixed: the same
command gives the same numbers. Every stage shows its progress and time left
(stage i/n, with the time left of all stages): a bar on a terminal, a line
every 30 s when the output goes to a file."""


def configure_parser(parser):
    """The options of `granstab reproduce` on an argparse parser."""
    parser.description = HELP
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"small scenes (N = 10-64), a few minutes, instead of the full run (N = 500, {FULL_TIME_ESTIMATE})",
    )
    parser.add_argument("--out", default="granstab-reproduce", help="output directory (default ./granstab-reproduce)")
    parser.add_argument(
        "--from-existing",
        action="store_true",
        help="reuse the run files already in --out (compute only what is missing), then redraw",
    )
    return parser


def run_command(args) -> int:
    """Run `granstab reproduce` with parsed arguments; 1 if a figure failed."""
    try:
        reproduce(args.out, "quick" if args.quick else "full", from_existing=args.from_existing)
    except RuntimeError as exc:
        print(f"granstab reproduce: {exc}", file=sys.stderr)
        return 1
    return 0
