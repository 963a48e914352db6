"""`granstab ensemble-report DIR`: DIR/summary.h5, DIR/report.md and
DIR/plots/*.png from the finished run files under DIR/runs."""

from __future__ import annotations

import os


def configure_parser(parser):
    parser.description = (
        "Statistics with bootstrap error bars over the finished runs of an ensemble directory "
        "(written by granstab ensemble): DIR/summary.h5, DIR/report.md and PNG plots."
    )
    parser.add_argument("dir", help="ensemble directory (with runs/)")


def run_command(args) -> int:
    from .summary import summarize

    if not os.path.isdir(os.path.join(args.dir, "runs")):
        raise ValueError(f"{args.dir}: not an ensemble directory (no runs/ in it)")
    path = summarize(args.dir)
    print((path.parent / "report.md").read_text())
    return 0
