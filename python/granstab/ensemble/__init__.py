"""Ensembles of AQS runs on Dask: a sweep of parameters and seeds
(granstab.ensemble.sweep), its runs on a dask.distributed cluster, one run
file each (granstab.ensemble.runs), on a cluster bound to loopback or
secured with TLS (granstab.ensemble.cluster), and the statistics over them
(granstab.ensemble.summary: censored onsets, granstab.ensemble.onset;
bootstrap errors, granstab.ensemble.bootstrap). See docs/ensemble.md.
dask is imported only when runs are executed."""

from .runs import run
from .sweep import Member, Sweep

__all__ = ["Member", "Sweep", "run"]
