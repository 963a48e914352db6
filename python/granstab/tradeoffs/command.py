"""`granstab tradeoffs [--n N] [--out DIR] [--quick]`: every knob's cost and
the error it buys, measured on one scene in one run (docs/tradeoffs.md)."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from ..progress import Stages, format_seconds
from .measure import FULL, QUICK, SEED, measure
from .report import settings_table, write_report
from .result import Report

HELP = (
    "For each knob (relaxation method and tolerance, Verlet dt, AQS strain step dgamma, bracketing "
    "precision, census method, kick amplitude) the cost of each setting and the error it buys against the "
    "tightest (or reference) setting, on one scene in one run; and how far gamma_c of the same event moves "
    "between strain-step paths and between relaxation methods. Writes DIR/report.md, report.json and two PNG plots."
)


def _disks(text):
    v = int(text)
    if v < 8:
        raise argparse.ArgumentTypeError(f"must be an integer >= 8, got {text}")
    return v


def configure_parser(parser):
    parser.description = HELP
    parser.add_argument(
        "--n", type=_disks, default=None, help=f"disks (default {FULL.n} for the full plan, {QUICK.n} for --quick)"
    )
    parser.add_argument("--out", default="granstab-tradeoffs", help="output directory (default ./granstab-tradeoffs)")
    parser.add_argument("--quick", action="store_true", help="the smoke-test plan (fewer settings per knob)")
    parser.add_argument("--seed", type=int, default=SEED, help=f"the scene's seed (default {SEED})")
    parser.add_argument(
        "--table", metavar="REPORT_JSON", help="print the settings table of a stored report.json and exit"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress lines")
    return parser


def run_command(args) -> int:
    if args.table:
        print(settings_table(_stored_report(args.table)))
        return 0
    from threadpoolctl import threadpool_limits

    plan = QUICK if args.quick else FULL
    if args.n is not None:
        plan = dataclasses.replace(plan, n=args.n)
    stages = Stages(enabled=not args.no_progress)
    stages.say(f"granstab tradeoffs: N = {plan.n}, {plan.name} plan, output {args.out}")
    # one BLAS thread: the costs are then those of one core, and dense spectra the same bits on every run
    with threadpool_limits(limits=1, user_api="blas"):
        report = measure(plan, args.out, seed=args.seed, stages=stages)
    path = write_report(report, args.out)
    stages.say(f"finished in {format_seconds(stages.elapsed())}: {path}")
    print(settings_table(report), file=sys.stdout)
    return 0


def _stored_report(path: str) -> Report:
    """The report.json at `path`; unreadable or not a tradeoffs report: an
    InvalidInput naming the file and what is wrong."""
    from ..errors import InvalidInput

    try:
        with open(path) as f:
            return Report.from_json(f.read())
    except OSError as exc:
        raise InvalidInput(f"{path}: cannot read it ({exc.strerror or exc})") from None
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InvalidInput(f"{path}: not a tradeoffs report.json ({type(exc).__name__}: {exc})") from None
