"""`granstab ensemble-report DIR`: DIR/summary.h5, DIR/report.md and
DIR/plots/*.png from the finished run files under DIR/runs."""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path


def configure_parser(parser):
    parser.description = (
        "Statistics with bootstrap error bars over the finished runs of an ensemble directory "
        "(written by granstab ensemble): DIR/summary.h5, DIR/report.md and PNG plots."
    )
    parser.add_argument("dir", help="ensemble directory (with runs/)")


def summarize_on_terminal(out) -> Path:
    """granstab.ensemble.summary.summarize, its censoring warnings printed
    on stderr as lines of their own (other warnings shown as usual)."""
    from .onset import CensoredOnsetWarning
    from .summary import summarize

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CensoredOnsetWarning)
        path = summarize(out)
    for w in caught:
        if issubclass(w.category, CensoredOnsetWarning):
            print(f"granstab ensemble: warning: {w.message}", file=sys.stderr)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    return path


def run_command(args) -> int:
    if not os.path.isdir(os.path.join(args.dir, "runs")):
        raise ValueError(f"{args.dir}: not an ensemble directory (no runs/ in it)")
    path = summarize_on_terminal(args.dir)
    print((path.parent / "report.md").read_text())
    return 0
