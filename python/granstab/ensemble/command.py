"""`granstab ensemble SWEEP.toml --out DIR`: run a sweep on Dask, then write
its report (granstab ensemble-report, granstab.ensemble.report_command)."""

from __future__ import annotations

import sys

from .cluster import DEFAULT_DASHBOARD, TLS_CONFIG
from .runs import DEFAULT_RETRIES, DEFAULT_WORKERS


def configure_parser(parser):
    parser.description = (
        "Run every member of a sweep (a TOML file with [scene] and [protocol] tables of granstab aqs "
        "options, lists for the values to sweep, and seeds) as one AQS run file each under DIR/runs, on a "
        "local Dask cluster or an existing scheduler; then write DIR/summary.h5 and DIR/report.md. "
        "Running it again skips finished runs and resumes unfinished ones (docs/ensemble.md)."
    )
    parser.add_argument("sweep", help="sweep file (TOML)")
    parser.add_argument("--out", required=True, help="output directory")
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="address of a running Dask scheduler (tls://host:8786 with certificates; tcp:// is unencrypted: "
        "see docs/ensemble.md)",
    )
    where.add_argument(
        "--workers",
        type=int,
        default=DEFAULT_WORKERS,
        help=f"worker processes of the local cluster (default {DEFAULT_WORKERS})",
    )
    parser.add_argument(
        "--threads",
        type=int,
        help="force-kernel threads per worker of the local cluster (default: cores // workers)",
    )
    parser.add_argument(
        "--dashboard",
        metavar="HOST:PORT",
        help=f"where the local cluster's dashboard listens (default {DEFAULT_DASHBOARD}: this machine only, a free "
        "port; 0.0.0.0:8787 exposes it to the network); its address is printed",
    )
    for option, what, key in zip(
        ("--tls-ca-file", "--tls-cert", "--tls-key"), ("CA certificate", "client certificate", "client key"), TLS_CONFIG
    ):
        parser.add_argument(
            option, metavar="FILE", help=f"{what} for a tls:// scheduler (default: dask's config {key})"
        )
    parser.add_argument(
        "--redo-failed", action="store_true", help="recompute corrupt run files and retry the runs that failed"
    )
    parser.add_argument(
        "--retries",
        type=int,
        default=DEFAULT_RETRIES,
        help=f"retries of a task that raised (default {DEFAULT_RETRIES})",
    )
    parser.add_argument("--no-report", action="store_true", help="do not write the report at the end")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_command(args) -> int:
    from .._arrays import count
    from ..budget import bounded_workers
    from ..errors import InvalidInput
    from .cluster import connect, dashboard_address
    from .report_command import summarize_on_terminal
    from .runs import run
    from .sweep import Sweep

    sweep = Sweep.from_toml(args.sweep)
    # a local cluster's workers share this machine's cores; a scheduler's are its own
    workers = (
        count("--workers", args.workers, minimum=1) if args.scheduler else bounded_workers("--workers", args.workers)
    )
    retries = count("--retries", args.retries)
    threads = None if args.threads is None else count("--threads", args.threads, minimum=1)
    members = sweep.members()
    print(f"# granstab ensemble: {len(members)} runs into {args.out}", file=sys.stderr)
    client = None
    if args.scheduler:
        if args.dashboard is not None:
            raise InvalidInput("--dashboard: for the local cluster; a scheduler of your own has its own dashboard")
        client = connect(args.scheduler, args.tls_ca_file, args.tls_cert, args.tls_key)
    elif any(v is not None for v in (args.tls_ca_file, args.tls_cert, args.tls_key)):
        raise InvalidInput("--tls-ca-file, --tls-cert, --tls-key: for a tls:// --scheduler only")
    dashboard = DEFAULT_DASHBOARD if args.dashboard is None else dashboard_address(args.dashboard)
    try:
        paths = run(
            sweep,
            args.out,
            client=client,
            workers=workers,
            threads=threads,
            redo_failed=args.redo_failed,
            retries=retries,
            progress=not args.no_progress,
            dashboard=dashboard,
        )
    finally:
        if client is not None:
            client.close()
    if not args.no_report:
        print(f"# granstab ensemble: report {summarize_on_terminal(args.out).parent / 'report.md'}", file=sys.stderr)
    missing = len(members) - len(paths)
    if missing:
        print(f"granstab ensemble: {missing} of {len(members)} runs not finished (see progress.json)", file=sys.stderr)
        return 1
    return 0
