"""Sizes bounded before allocation: an estimate of the memory a request
needs (particles, dense spectra, records) against the memory the machine
has available, refused with both numbers (InvalidInput) unless the caller
overrides the limit. The estimates are upper bounds of the arrays granstab
allocates; they ignore the interpreter and the libraries' own few hundred MB.
"""

from __future__ import annotations

import os

from .errors import InvalidInput

BYTES_PER_PARTICLE = 4096
"""The core's state, forces, cell and Verlet lists and contact histories of
one disk (a few hundred doubles at z ~ 4-6 and the default skin), with the
Python-side copies of a state: generous, so that the estimate stays a bound."""
DENSE_COPIES = 4
#: reduced dimension above which dense LAPACK is refused (memory and hours).
DENSE_LIMIT = 40_000
"""A dense spectrum of D (3N x 3N) holds the real matrix, its complex
eigenvectors (two doubles each) and LAPACK's workspace: about 4 complex
copies of 9 N^2 entries."""
MEMBER_BYTES = 4096
"""One member of an ensemble sweep: its scene, protocol and bookkeeping (an
upper bound; its run file is written to disk, not held)."""
RECORD_BYTES = 88
"""One record of granstab.dynamics.follow (its preallocated columns)."""


def available_memory() -> int:
    """Bytes the machine can give now (MemAvailable; the physical memory where
    /proc is missing)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")


def packing_bytes(n: int) -> int:
    return BYTES_PER_PARTICLE * int(n)


def dense_spectrum_bytes(n: int) -> int:
    dofs = 3 * int(n)
    return DENSE_COPIES * 16 * dofs * dofs


def check_dense_size(dofs: int, what: str) -> None:
    """Refuse (InvalidInput naming `what`) a dense eigendecomposition of more
    than DENSE_LIMIT degrees of freedom: the one size rule of census(method=
    "dense") and of the command line's --spectrum dense."""
    if dofs > DENSE_LIMIT:
        raise InvalidInput(
            f"{what}: dense eigenvalues refused for {dofs} degrees of freedom (more than {DENSE_LIMIT}, "
            "cubic cost); use slicing or shift-invert"
        )


def check_memory(what: str, estimate: int, limit: int | None = None) -> None:
    """Refuse `what` when its estimated bytes exceed `limit` (default: the
    available memory), naming both; limit=-1 turns the check off."""
    if limit == -1:
        return
    source = "the memory available" if limit is None else "memory_limit"
    limit = available_memory() if limit is None else int(limit)
    if estimate > limit:
        raise InvalidInput(
            f"{what}: needs about {_size(estimate)}, more than {_size(limit)} ({source}); "
            "set memory_limit (--memory-limit) to override"
        )


def _size(nbytes: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if nbytes < 1024 or unit == "TiB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1024
    return f"{nbytes:.3g} TiB"


def bounded_workers(name: str, workers: int, per_core: int = 2) -> int:
    """A worker count checked against the cores (at most per_core per core,
    so that the defaults fit a single-core machine too): more workers than
    that only wait for each other, and each holds its own memory."""
    from ._arrays import count

    cores = os.cpu_count() or 1
    return count(name, workers, minimum=1, maximum=per_core * cores)


def usable_cores() -> int:
    """The cores this process may run on (its affinity mask, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # no affinity masks (macOS, Windows)
        return os.cpu_count() or 1


AUTO_WORKERS_FROM = 300
"""bracket_workers="auto" starts worker processes from this many particles:
below it the events of a step take less time than starting the workers
(each imports granstab, numpy and scipy once per run)."""
AUTO_WORKERS_MAX = 4
"""and at most this many: a step rarely has the events to keep more busy."""
