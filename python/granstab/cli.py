"""Command line.

granstab run      prepare a jammed packing, shear it by AQS, print a table
granstab aqs      the paper's AQS experiment with eigen-tracking of complex
                  pairs, event bracketing and an HDF5 file that resumes
granstab inspect  summary of an AQS run file (events, strains, growth rates), --plot
granstab export   its states as a GSD or extended-XYZ trajectory
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
import warnings

import numpy as np

from ._arrays import count, real_number
from .aqs.protocol import SPECTRUM_METHODS, Protocol, Scene
from .budget import AUTO_WORKERS_FROM, AUTO_WORKERS_MAX, DENSE_LIMIT, check_dense_size
from .errors import GranstabError, InvalidInput
from .model import NORMAL_LAWS, TANGENTIAL_LAWS, TANGENTIAL_STIFFNESS, Model
from .packing import FINISH_METHODS, PAPER_TOL, RELAX_METHODS, START_METHODS, STEP_RELAX_METHODS
from .prepare import DEFAULT_FINISH, DEFAULT_START, NEWTON_MIN_N, NEWTON_SWITCHES, finish_method
from .schema import TIMING_COLUMNS

# The parser needs only the light modules above (numpy and the core): a
# command's heavy modules (spectra, plots, Dask) are imported when it runs.


def complex_pairs(packing):
    """Number of complex-conjugate pairs of D and the largest growth rate
    omega_i = Im sqrt(lambda) (dense eigenvalues, granstab.spectrum's
    threshold: small packings only)."""
    from .spectrum import dense_spectrum

    s = dense_spectrum(packing)
    rates = s.growth_rates
    return int(rates.size), float(rates.max()) if rates.size else 0.0


def run(args) -> int:
    from .budget import check_memory, dense_spectrum_bytes, packing_bytes
    from .prepare import random_packing

    dense = dense_spectrum_bytes(args.n) if args.n <= args.max_dense else 0
    check_memory(f"--n {args.n}", packing_bytes(args.n) + dense, args.memory_limit)
    model = scene_model(args)
    t0 = time.perf_counter()
    p = random_packing(
        args.n,
        phi=args.phi,
        seed=args.seed,
        model=model,
        threads=args.threads,
        start=args.prepare_start,
        finish=args.prepare_finish,
    )
    print(f"# granstab: N = {p.n}, phi = {args.phi}, L = {p.box_side:.4f}, model = {model}")
    how = (
        "FIRE" if finish_method(args.n, "fire", args.prepare_finish) == "relax" else "FIRE, then Newton on the energy,"
    )
    print(
        f"# prepared in {time.perf_counter() - t0:.2f} s ({args.prepare_start} start, frictionless {how} "
        f"to max|f| < {PAPER_TOL:g}, then friction on)"
    )
    spectrum = p.n <= args.max_dense
    head = f"{'step':>5} {'gamma':>10} {'sigma_xy':>12} {'P':>12} {'max|f|':>10} {'z':>6} {'sliding':>7} {'iters':>7}"
    print(head + (f" {'pairs':>5} {'max omega_i':>12}" if spectrum else ""))
    for step in range(args.steps + 1):
        if step:
            p.shear(args.dgamma)
        r = p.relax(args.relax, tol=args.tol)
        z = p.contact_numbers().mean()
        line = (
            f"{step:5d} {p.gamma:10.3e} {p.shear_stress():12.5e} {p.pressure():12.5e} {p.max_force():10.2e} "
            f"{z:6.3f} {p.sliding_contacts():7d} {r.iterations:7d}"
        )
        if spectrum:
            npairs, growth = complex_pairs(p)
            line += f" {npairs:5d} {growth:12.4e}"
        print(line, flush=True)
    return 0


def _option(convert, **limits):
    """An argparse type: `convert` the text, then the package's validator
    (granstab._arrays) with `limits`; its message, without the field name
    argparse already gives, becomes the usage error."""
    check = real_number if convert is float else count

    def parse(text):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected {'a number' if convert is float else 'an integer'}, got {text!r}"
            ) from None
        try:
            return check("value", value, **limits)
        except InvalidInput as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix("value: ")) from None

    parse.__name__ = f"{convert.__name__} option"
    return parse


_positive_float = _option(float, positive=True)
_nonneg_float = _option(float, minimum=0.0)
_positive_int = _option(int, minimum=1)


def _workers_option(text: str) -> int | str:
    """A worker count: "auto" or a positive integer."""
    return "auto" if text == "auto" else _positive_int(text)


_nonneg_int = _option(int, minimum=0)


class _Renamed(argparse.Action):
    """An option's old spelling: stores into the new option's dest, with a
    DeprecationWarning naming the new spelling (accepted for one version)."""

    def __init__(self, option_strings, dest, new: str, **kwargs):
        self.new = new
        super().__init__(option_strings, dest, help=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        warnings.warn(f"{option_string} is deprecated: use {self.new}", DeprecationWarning, stacklevel=1)
        setattr(namespace, self.dest, values)


def add_scene_options(parser, n: int, mu: float):
    """The scene: size, density, friction and force laws (one option per slot of granstab.Model)."""
    parser.add_argument("--n", type=_positive_int, default=n, help=f"number of disks (default {n})")
    parser.add_argument("--phi", type=_positive_float, default=0.88, help="packing fraction (default 0.88)")
    parser.add_argument("--mu", type=_nonneg_float, default=mu, help=f"friction coefficient (default {mu:g})")
    parser.add_argument("--normal", default=Model.normal, choices=NORMAL_LAWS)
    parser.add_argument("--tangential", default=Model.tangential, choices=TANGENTIAL_LAWS)
    parser.add_argument("--tangential-stiffness", default=Model.tangential_stiffness, choices=TANGENTIAL_STIFFNESS)
    parser.add_argument(
        "--stiffness",
        dest="tangential_stiffness",
        choices=TANGENTIAL_STIFFNESS,
        action=_Renamed,
        new="--tangential-stiffness",
    )


def scene_model(args) -> Model:
    """The Model of add_scene_options' options."""
    return Model(
        normal=args.normal, tangential=args.tangential, mu=args.mu, tangential_stiffness=args.tangential_stiffness
    )


#: options of `granstab aqs` that are Protocol fields of the same name
_PROTOCOL_OPTIONS = (
    "dgamma",
    "gamma_max",
    "relax",
    "tol",
    "spectrum",
    "k",
    "bracket_precision",
    "bracket_workers",
    "checkpoint_seconds",
)


def aqs(args) -> int:
    from threadpoolctl import threadpool_limits

    from .aqs.run import AQSRun
    from .io import StepFrames
    from .storage import writable_path

    model = scene_model(args)
    scene = Scene(
        n=args.n, phi=args.phi, seed=args.seed, model=model, prepare_relax=args.prepare_relax, threads=args.threads
    )
    band = None if args.band is None else tuple(args.band)
    same_name = {name: getattr(args, name) for name in _PROTOCOL_OPTIONS}
    proto = Protocol(
        **same_name,
        targets=tuple(args.target or ()),
        band=band,
        bracket=not args.no_bracket,
        stop_after_births=args.births,
    )
    if args.spectrum == "dense":
        check_dense_size(3 * args.n, f"--spectrum dense (N = {args.n})")
    writable_path(args.out)
    resumed = os.path.exists(args.out)
    print(f"# granstab aqs: {'resuming' if resumed else 'writing'} {args.out}", file=sys.stderr)
    # One BLAS thread by default: LAPACK results are then the same bits on
    # every run (resuming relies on it), and BLAS threads do not fight the
    # force kernels or other jobs for the cores.
    frames = None if args.trajectory is None else StepFrames(args.trajectory, args.trajectory_every)
    with threadpool_limits(limits=args.blas_threads, user_api="blas"):
        try:
            run = AQSRun(
                args.out, scene, proto, progress=not args.no_progress, on_step=frames, memory_limit=args.memory_limit
            )
            run.run()
        finally:
            if frames is not None:
                frames.close()
    print(inspect_text(args.out))
    return 0


def inspect_text(path) -> str:
    """The run file's summary, after every check of granstab.runcheck (a
    file that fails one is refused by name, never summarized)."""
    from .bracketing import EVENT_BIRTH
    from .runcheck import check_run
    from .storage import RunFile

    run_file = RunFile(path)
    d = run_file.read()
    checks = check_run(run_file)[1].lines(d.schema) if d.checkpoint is not None else ["  checks: no checkpoint yet"]
    sc, pr, rec, ev, pairs = d["scene"], d["protocol"], d["records"], d["events"], d["pairs"]
    ck = d["checkpoint"] or {}
    out = [
        f"run {path}",
        f"  scene: N = {sc['n']}, phi = {sc['phi']}, seed = {sc['seed']}, {sc['normal']} + {sc['tangential']} "
        f"({sc['tangential_stiffness']}), mu = {sc['mu']}",
        f"  protocol: dgamma = {pr['dgamma']}, gamma_max = {pr['gamma_max']}, relax = {pr['relax']} to {pr['tol']}, "
        f"spectrum = {pr['spectrum']}, bracketing = {bool(pr['bracket'])} to {pr['bracket_precision']}",
        *checks,
    ]
    nrec = len(rec.get("gamma", []))
    if nrec:
        out.append(
            f"  steps recorded: {nrec} (gamma {rec['gamma'][0]:.6g} .. {rec['gamma'][-1]:.6g}), "
            f"{'finished' if ck.get('finished') else 'not finished (resume with the same command)'}"
        )
        out.append(
            f"  max residual {np.max(rec['residual']):.2e}; complex pairs per step: max {int(np.max(rec['n_pairs']))}, "
            f"last {int(rec['n_pairs'][-1])}; largest omega_i {np.max(rec['max_omega_i']):.4e}"
        )
        t = {k: float(np.mean(rec[k])) for k in TIMING_COLUMNS}
        out.append("  mean seconds per step: " + ", ".join(f"{k[2:]} {v:.3g}" for k, v in t.items()))
    nev = len(ev.get("kind", []))
    out.append(f"  events: {nev}")
    if nev:
        out.append(
            f"  {'#':>3} {'kind':>5} {'track':>5} {'gamma_c':>14} {'+-':>8} {'Re lambda_c':>11} "
            f"{'x (real side)':>15} {'x (complex side)':>17} {'max omega_i':>11}"
        )
        track_omega: dict[int, float] = {}
        if len(pairs.get("track", [])):
            for tid, om in zip(pairs["track"], pairs["omega_i"]):
                track_omega[int(tid)] = max(track_omega.get(int(tid), 0.0), float(om))
        for k in range(nev):
            kind = "birth" if ev["kind"][k] == EVENT_BIRTH else "death"
            err = 0.5 * (ev["gamma_hi"][k] - ev["gamma_lo"][k])
            xr = f"{ev['x_real'][k]:.3f}+-{ev['x_real_err'][k]:.3f}" if np.isfinite(ev["x_real"][k]) else "-"
            xc = f"{ev['x_complex'][k]:.3f}+-{ev['x_complex_err'][k]:.3f}" if np.isfinite(ev["x_complex"][k]) else "-"
            om = track_omega.get(int(ev["track"][k]), float("nan"))
            out.append(
                f"  {k:3d} {kind:>5} {int(ev['track'][k]):5d} {ev['gamma_c'][k]:14.9f} {err:8.1e} "
                f"{ev['lam_c'][k]:11.5f} {xr:>15} {xc:>17} {om:11.4e}"
            )
    return "\n".join(out)


def inspect(args) -> int:
    print(inspect_text(args.file))
    if args.plot is not None:
        from .overview import plot_run

        print(f"  plot: {plot_run(args.file, args.plot or None)}")
    return 0


# Subcommands that live in their own module: name -> (module, help). Each
# module has configure_parser(parser) and run_command(args) -> exit code.
COMMANDS = {
    "reproduce": ("granstab.reproduce", "regenerate the paper's Figs. 1-12 (PNG) and a Markdown report"),
    "ensemble": ("granstab.ensemble.command", "run a sweep of AQS runs on Dask (local or a cluster), then its report"),
    "ensemble-report": ("granstab.ensemble.report_command", "statistics and plots of an ensemble directory"),
    "tradeoffs": ("granstab.tradeoffs.command", "what each speed/accuracy knob costs and the error it buys (report)"),
    "export": ("granstab.io.export", "a run file's states as a GSD (OVITO, freud, HOOMD) or extended-XYZ trajectory"),
}


def add_run_options(sub) -> None:
    """The `granstab run` subcommand."""
    r = sub.add_parser("run", help="prepare a jammed packing and shear it by AQS")
    add_scene_options(r, n=128, mu=0.5)
    r.add_argument("--steps", type=_nonneg_int, default=20, help="AQS steps (default 20)")
    _protocol_option(r, "--dgamma", _positive_float, "strain step (default {})")
    _add_relax_option(r, "--relax", "relaxation after each step (default {})")
    _protocol_option(r, "--tol", _positive_float, "equilibrium tolerance on max|f| (default {})")
    r.add_argument("--seed", type=_nonneg_int, default=0)
    r.add_argument("--threads", type=_positive_int, default=1)
    r.add_argument(
        "--prepare-start",
        default=DEFAULT_START,
        choices=START_METHODS,
        help="start of the preparation: compressed from a dilute state, or uniform random positions at phi "
        f"(default {DEFAULT_START}, docs/preparation.md)",
    )
    r.add_argument(
        "--prepare-finish",
        default=DEFAULT_FINISH,
        choices=FINISH_METHODS,
        help="last decades of the preparation: by FIRE (relax), by Newton on the energy from max|f| = "
        f"{NEWTON_SWITCHES['newton']:g} (newton) or {NEWTON_SWITCHES['late-newton']:g} (late-newton), or auto: "
        f"late-newton from N = {NEWTON_MIN_N} on, else relax (default "
        f"{DEFAULT_FINISH}, docs/preparation.md)",
    )
    r.add_argument(
        "--max-dense", type=_nonneg_int, default=600, help="largest N for which the spectrum is computed densely"
    )
    add_memory_option(r)


def add_memory_option(parser) -> None:
    """--memory-limit: the bound of granstab.budget's estimate."""
    parser.add_argument(
        "--memory-limit",
        type=_option(int, minimum=-1),
        default=None,
        metavar="BYTES",
        help="refuse scenes whose estimated memory exceeds this (default: the memory available; -1: no check)",
    )


def _protocol_option(parser, flag: str, kind, help_text: str, field: str | None = None) -> None:
    """An option whose default is the Protocol field `field` (by default the
    flag's name); help_text's {} shows it (1e-4 rather than 0.0001)."""
    default = getattr(Protocol, field or flag[2:].replace("-", "_"))
    shown = np.format_float_scientific(default, trim="-", exp_digits=1) if 0 < default < 1 else f"{default:g}"
    parser.add_argument(flag, type=kind, default=default, help=help_text.format(shown))


def _add_relax_option(parser, flag: str, help_text: str, choices=RELAX_METHODS, default: str = "fire") -> None:
    """A choice of relaxation method (packing.RELAX_METHODS by default, FIRE by default)."""
    parser.add_argument(flag, default=default, choices=choices, help=help_text.format(default))


def add_aqs_options(sub) -> None:
    """The `granstab aqs` subcommand: scene, protocol and output."""
    a = sub.add_parser(
        "aqs",
        help="AQS shear with eigen-tracking of complex pairs, written to an HDF5 file",
        description="The paper's AQS experiment (§V). Running it again with the same options "
        "and file resumes from the last checkpoint.",
    )
    a.add_argument("--out", required=True, help="HDF5 run file (resumed if it exists)")
    add_scene_options(a, n=500, mu=10.0)
    a.add_argument("--seed", type=_nonneg_int, default=0)
    _add_relax_option(a, "--prepare-relax", "relaxation of the frictionless preparation")
    _protocol_option(a, "--dgamma", _positive_float, "strain step (default {})")
    _protocol_option(a, "--gamma-max", _positive_float, "final strain (default {})")
    _add_relax_option(
        a,
        "--relax",
        "relaxation after each step (default {}: Newton along the linear response of the state before the "
        "step; damped: the paper's; newton: damped + exact-K finisher)",
        choices=STEP_RELAX_METHODS,
        default=Protocol.relax,
    )
    _protocol_option(a, "--tol", _positive_float, "equilibrium tolerance on max|f| (default {})")
    a.add_argument(
        "--spectrum",
        default=Protocol.spectrum,
        choices=SPECTRUM_METHODS,
        help=f"census of complex pairs: dense (up to 3N = {DENSE_LIMIT} DOFs), slicing (all pairs in --band, any N), "
        "shift-invert (the --k eigenvalues nearest each --target)",
    )
    _protocol_option(a, "--k", _positive_int, "eigenvalues per shift (default {})")
    a.add_argument("--target", type=_option(float), action="append", help="shift-invert target (repeatable; default 0)")
    a.add_argument("--band", type=_option(float), nargs=2, metavar=("LOW", "HIGH"), help="Re lambda band for slicing")
    a.add_argument("--no-bracket", action="store_true", help="do not bracket the births and deaths of pairs")
    _protocol_option(a, "--bracket-precision", _positive_float, "strain precision of gamma_c (default {})")
    a.add_argument(
        "--bracket-workers",
        type=_workers_option,
        default=Protocol.bracket_workers,
        help="worker processes bracketing the events of a step: a number, or auto (default: one per core from "
        f"N = {AUTO_WORKERS_FROM} on, at most {AUTO_WORKERS_MAX}; results are the same for any number)",
    )
    _protocol_option(
        a, "--births", _nonneg_int, "stop after this many births (default {}: run to gamma-max)", "stop_after_births"
    )
    _protocol_option(a, "--checkpoint-seconds", _positive_float, "checkpoint interval (default {} s)")
    a.add_argument("--threads", type=_positive_int, default=1, help="threads of the force kernels")
    a.add_argument(
        "--blas-threads",
        type=_positive_int,
        default=1,
        help="BLAS/LAPACK threads of the dense spectra (default 1: bit-reproducible runs)",
    )
    add_memory_option(a)
    a.add_argument("--no-progress", action="store_true", help="no progress bar")
    a.add_argument(
        "--trajectory",
        metavar="FILE.gsd",
        help="also write the states as a GSD trajectory (HOOMD schema: OVITO, freud), the step's record under log/",
    )
    a.add_argument(
        "--trajectory-every", type=_positive_int, default=1, metavar="K", help="a frame every K steps (default 1)"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="granstab", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)
    add_run_options(sub)
    add_aqs_options(sub)
    i = sub.add_parser("inspect", help="summary of an AQS run file")
    i.add_argument("file")
    i.add_argument(
        "--plot",
        nargs="?",
        const="",
        metavar="PNG",
        help="also draw sigma_xy, P, pairs and max omega_i against gamma, births and deaths marked "
        "(default PNG: the run file's name with .png)",
    )
    chosen = _chosen_command(sys.argv[1:] if argv is None else argv)
    for name, (module, help_text) in COMMANDS.items():
        parser = sub.add_parser(name, help=help_text)
        if name == chosen:  # the others' modules stay unimported
            importlib.import_module(module).configure_parser(parser)
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        warnings.filterwarnings("always", category=DeprecationWarning, module="granstab")
        args = ap.parse_args(argv)
        return _dispatch(args)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as the command line shows it: one line, no source."""
    print(f"granstab: warning: {message}", file=sys.stderr)


def _dispatch(args) -> int:
    try:
        if args.command in COMMANDS:
            return importlib.import_module(COMMANDS[args.command][0]).run_command(args)
        if args.command == "aqs":
            return aqs(args)
        if args.command == "inspect":
            if not os.path.exists(args.file):
                raise ValueError(f"{args.file}: no such file")
            return inspect(args)
        return run(args)
    except (GranstabError, ValueError, TypeError, OSError, KeyError) as exc:
        print(f"granstab: error: {_one_line(exc)}", file=sys.stderr)
        return 2 if isinstance(exc, InvalidInput) or not isinstance(exc, GranstabError) else 1
    except KeyboardInterrupt:
        print("granstab: interrupted (the run file holds the last checkpoint)", file=sys.stderr)
        return 130


def _chosen_command(argv) -> str | None:
    """The subcommand named in argv (its first word that is not an option)."""
    words = [a for a in argv if not a.startswith("-")]
    return words[0] if words else None


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (h5py's and the OS's can span several)."""
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":
    sys.exit(main())
