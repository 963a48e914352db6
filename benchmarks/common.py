"""What the benchmarks share: their argument parser, where they cache, a
packing cached as one .npz of its state (granstab.PackingState's arrays),
and the closing table with its JSON copy."""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

import granstab as gs
from granstab.errors import InvalidInput

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "results")


def parser(doc: str | None, sizes: list[int] | None = None) -> argparse.ArgumentParser:
    """A benchmark's argument parser, its module docstring `doc` as the help;
    with `sizes`, the option --sizes (numbers of disks N) defaulting to them."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    if sizes is not None:
        ap.add_argument("--sizes", type=int, nargs="+", default=sizes, help=f"numbers of disks N (default {sizes})")
    return ap


def aqs_scene_options(ap: argparse.ArgumentParser, gamma_max: float) -> None:
    """The options of `granstab aqs` that set the main scene of the paper's
    experiment (N = 500, phi = 0.86, mu = 10, seed 0, dgamma = 1e-4)."""
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--phi", type=float, default=0.86)
    ap.add_argument("--mu", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--dgamma", type=float, default=1e-4)
    ap.add_argument("--gamma-max", type=float, default=gamma_max)


def save_packing(path: str, p: gs.Packing) -> None:
    """p's whole state in `path` (.npz), directories made as needed."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    np.savez(path, **p.state.as_arrays())


def load_packing(path: str, model: gs.Model) -> gs.Packing | None:
    """The packing save_packing wrote to `path` under `model`; None when
    there is none (or the file is of an older layout: the caller makes it again)."""
    if not os.path.exists(path):
        return None
    with np.load(path) as arrays:
        try:
            state = gs.PackingState.from_arrays(dict(arrays), path)
        except InvalidInput:
            return None
    return gs.Packing.from_state(state, model)


def print_rows(rows: list, table, json_path: str | None) -> None:
    """The benchmark's table of `rows` on stdout, and the rows as JSON in json_path (if given)."""
    print(table(rows))
    if json_path:
        with open(json_path, "w") as fh:
            json.dump(rows, fh, indent=1)
