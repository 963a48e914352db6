"""The Dask cluster a sweep runs on: a LocalCluster of this machine, every
server of it (scheduler, nannies, workers, dashboard) bound to the loopback
interface, or a client of a scheduler of one's own, secured with TLS
(`tls://` addresses, distributed.Security from options or dask's config).

A Dask scheduler runs whatever a connected client submits, on every one of
its workers: a scheduler reachable from a network without TLS lets anyone
on it run code as the workers' user (docs/ensemble.md)."""

from __future__ import annotations

import importlib.util
import ipaddress
import os
import sys

from ..errors import InvalidInput

# Force-kernel threads of a task, set in the worker's environment (the
# LocalCluster sets it; on a cluster of your own, see docs/ensemble.md).
THREADS_ENV = "GRANSTAB_THREADS"
# The BLAS/LAPACK libraries read these when numpy is first imported.
BLAS_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
# One BLAS thread, as `granstab aqs` by default: the dense spectra are then
# the same bits in every process, which resuming and the equality with a
# serial run rely on.
BLAS_THREADS = 1
LOOPBACK = "127.0.0.1"
# The LocalCluster's dashboard: loopback only, on a free port.
DEFAULT_DASHBOARD = f"{LOOPBACK}:0"
# dask's config keys of a client's certificates (what Security() reads).
TLS_CONFIG = ("distributed.comm.tls.ca-file", "distributed.comm.tls.client.cert", "distributed.comm.tls.client.key")


def dashboard_address(text: str) -> str:
    """`--dashboard`: HOST:PORT (port 0: a free one). The host must be
    given: dask reads ':PORT' as every interface."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or int(port) > 65535:
        raise InvalidInput(
            f"--dashboard: expected HOST:PORT (127.0.0.1:8787; 0.0.0.0:8787 to expose it to the network), got {text!r}"
        )
    return text


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1, an IPv4-mapped loopback and 'localhost'."""
    if host == "localhost":
        return True
    try:
        ip = ipaddress.ip_address(host.strip("[]"))
    except ValueError:
        return False
    mapped = getattr(ip, "ipv4_mapped", None)
    return (mapped or ip).is_loopback


def local_client(workers: int, threads: int | None = None, dashboard: str = DEFAULT_DASHBOARD, security=None):
    """A LocalCluster of `workers` processes, one task each, the cores
    shared between them: BLAS at BLAS_THREADS, force kernels at `threads`
    (default cores // workers; small packings run faster on 1). The env
    reaches the worker processes before they import numpy. Every server
    listens on LOOPBACK, the dashboard on `dashboard` (HOST:PORT);
    `security` (a distributed.Security): TLS between all of them."""
    from dask.distributed import Client, LocalCluster

    threads = max(1, (os.cpu_count() or 1) // workers) if threads is None else threads
    env = {name: str(BLAS_THREADS) for name in BLAS_ENV}
    env[THREADS_ENV] = str(threads)
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        env=env,
        host=LOOPBACK,
        protocol="tls://" if security is not None else "tcp://",
        security=security,
        dashboard_address=dashboard,
        worker_dashboard_address=None,
        silence_logs=40,
    )
    return Client(cluster, security=security)


def dashboard_note(client) -> str:
    """Where the local cluster's dashboard listens, for the terminal."""
    server = client.cluster.scheduler.http_server
    pages = "" if importlib.util.find_spec("bokeh") else " (its pages need the bokeh package)"
    return f"dashboard at http://{server.address}:{server.port}/status{pages}"


def tls_security(ca_file: str | None = None, cert: str | None = None, key: str | None = None):
    """A client's distributed.Security: each file given, else dask's config
    (TLS_CONFIG). Refuses a missing certificate or file by name."""
    import dask
    from distributed import Security

    options = ("--tls-ca-file", "--tls-cert", "--tls-key")
    files = [v if v is not None else dask.config.get(k, None) for v, k in zip((ca_file, cert, key), TLS_CONFIG)]
    if not files[0] or not files[1]:
        raise InvalidInput(
            "a tls:// scheduler needs a CA file and a client certificate: --tls-ca-file, --tls-cert "
            f"(and --tls-key unless the key is in the certificate file), or dask's config {', '.join(TLS_CONFIG)}"
        )
    for option, path in zip(options, files):
        # dask's config may hold the PEM text itself
        if path and not path.lstrip().startswith("-----BEGIN") and not os.path.isfile(path):
            raise InvalidInput(f"{option}: {path}: no such file")
    ca, client_cert, client_key = files
    return Security(require_encryption=True, tls_ca_file=ca, tls_client_cert=client_cert, tls_client_key=client_key)


def unencrypted_warning(address: str) -> str | None:
    """The warning for a scheduler address that is not loopback and not
    encrypted (None for tls:// and for loopback)."""
    from distributed.comm import parse_address, parse_host_port

    scheme, location = parse_address(address)
    if scheme != "tcp" or is_loopback(parse_host_port(location, 8786)[0]):
        return None
    return (
        f"{address} is not encrypted: any client that can reach it can run any code on its workers; "
        "use a tls:// scheduler (docs/ensemble.md)"
    )


def connect(address: str, ca_file: str | None = None, cert: str | None = None, key: str | None = None):
    """A Client of the scheduler at `address`: tls:// with tls_security();
    otherwise unsecured, with unencrypted_warning() on stderr."""
    from dask.distributed import Client
    from distributed.comm import parse_address

    if parse_address(address)[0] == "tls":
        return Client(address, security=tls_security(ca_file, cert, key))
    if any(v is not None for v in (ca_file, cert, key)):
        raise InvalidInput(f"--tls-ca-file, --tls-cert, --tls-key: need a tls:// scheduler address, got {address!r}")
    if (warning := unencrypted_warning(address)) is not None:
        print(f"granstab ensemble: warning: {warning}", file=sys.stderr)
    return Client(address)
