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
