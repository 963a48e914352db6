"""Ensembles of AQS runs on Dask: a sweep of parameters and seeds
(granstab.ensemble.sweep), its runs on a dask.distributed cluster, one run
file each (granstab.ensemble.runs), and the statistics over them with
bootstrap error bars (granstab.ensemble.summary). See docs/ensemble.md.
dask is imported only when runs are executed."""

from .runs import run
from .sweep import Member, Sweep

__all__ = ["Member", "Sweep", "run"]
