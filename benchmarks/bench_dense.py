"""Dense LAPACK on the scaled reduced matrix A = M^-1/2 K M^-1/2: what the
eigenvectors cost on top of the eigenvalues, and what a second BLAS thread buys.

    python benchmarks/bench_dense.py                          # N = 500 and 1000 (a few minutes)
    python benchmarks/bench_dense.py --sizes 500 --reps 2      # a quick look

Packings: random_packing(N, phi = 0.88, seed = 1, mu = 10), then --steps AQS
steps of 1e-4, each relaxed by FIRE to 5e-14. Per size, with one BLAS thread,
in alternating order over --reps rounds (best time of each route):

1. `eigvals`: scipy.linalg.eigvals (dgeev, no vectors), the reference;
2. `eig right`, `eig left+right`: scipy.linalg.eig (dgeev with vectors);
3. `schur`: dgehrd + dorghr + dhseqr with Schur vectors (the real Schur form
   T = Z^T A Z, what every eigenvector route needs first);
4. `schur + selected`: 3 plus dtrevc on the complex pairs only (one member of
   each pair, Im > 1e-9 max|lambda|), left and right, back-transformed by Z.

dhseqr and dtrevc are not in scipy.linalg.lapack; they are called through
scipy.linalg.cython_lapack's exported function pointers. Checks: every route's
eigenvalues match eigvals' one-to-one, with the same number of pairs, and the
selected vectors have relative residuals below 1e-10. With --threads 1 2,
eigvals is also timed on two OpenBLAS threads. Each route reports its best wall
and CPU time and their ratios to eigvals' in the same run. The machine is
shared: on one thread the CPU time is the steadier measure (time-sharing with
other jobs inflates the wall time); with threads the wall time is what counts
(CPU time then sums the threads, busy-waiting included).
"""

from __future__ import annotations

import ctypes
import time

import numpy as np
import scipy.linalg as sla
import scipy.linalg.lapack as lapack
import scipy.sparse as sp
from scipy.linalg import cython_lapack
from scipy.optimize import linear_sum_assignment
from threadpoolctl import threadpool_limits

import granstab as gs
from common import parser
from granstab import spectrum as S

PAIR_IM = 1e-9  # |Im| / max|lambda| above which an eigenvalue is a pair member here


def scaled_matrix(n: int, steps: int) -> np.ndarray:
    """Dense A = M^-1/2 K M^-1/2 of the reduced problem of a sheared frictional packing."""
    p = gs.random_packing(n, phi=0.88, seed=1, model=gs.Model(mu=10.0))
    for _ in range(steps):
        p.shear(1e-4)
        p.relax("fire", tol=5e-14)
    red = S.reduce_problem(p.stiffness_matrix(), S.mass_vector(p))
    K, m = red.K, red.mass
    s = sp.diags(1.0 / np.sqrt(m))
    return np.asfortranarray((s @ sp.csr_matrix(K) @ s).toarray())


# ------------------------------------------------------- LAPACK by pointer
def _lapack_fn(name: str, nargs: int):
    """A LAPACK routine from scipy.linalg.cython_lapack (all arguments by pointer)."""
    cap = cython_lapack.__pyx_capi__[name]
    get_name = ctypes.pythonapi.PyCapsule_GetName
    get_name.restype, get_name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    get_ptr = ctypes.pythonapi.PyCapsule_GetPointer
    get_ptr.restype, get_ptr.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    ptr = get_ptr(cap, get_name(cap))
    return ctypes.CFUNCTYPE(None, *([ctypes.c_void_p] * nargs))(ptr)


def _call(name: str, *args) -> None:
    """Call a LAPACK routine by pointer: arrays (Fortran order) as they are,
    str as a character, int as an integer, ctypes objects by address."""
    keep = [
        ctypes.c_char(a.encode()) if isinstance(a, str) else ctypes.c_int(a) if isinstance(a, int) else a for a in args
    ]  # alive until the call returns
    ptrs = [a.ctypes.data if isinstance(a, np.ndarray) else ctypes.addressof(a) for a in keep]
    _lapack_fn(name, len(ptrs))(*ptrs)


def real_schur(A: np.ndarray):
    """T, Z, wr, wi: dgehrd + dorghr + dhseqr(job 'S', compz 'V'), no balancing."""
    n = A.shape[0]
    lw = int(lapack.dgehrd_lwork(n)[0])
    hq, tau, info = lapack.dgehrd(A, lwork=lw)
    if info != 0:
        raise RuntimeError(f"dgehrd info {info}")
    Z, info = lapack.dorghr(hq, tau, lwork=lw)
    if info != 0:
        raise RuntimeError(f"dorghr info {info}")
    T = np.asfortranarray(np.triu(hq, -1))
    Z = np.asfortranarray(Z)
    wr, wi = np.zeros(n), np.zeros(n)
    query, info = np.zeros(1), ctypes.c_int(0)
    _call("dhseqr", "S", "V", n, 1, n, T, n, wr, wi, Z, n, query, -1, info)
    work = np.zeros(max(int(query[0]), n))
    _call("dhseqr", "S", "V", n, 1, n, T, n, wr, wi, Z, n, work, work.size, info)
    if info.value != 0:
        raise RuntimeError(f"dhseqr info {info.value}")
    return T, Z, wr, wi


def selected_vectors(T: np.ndarray, Z: np.ndarray, select: np.ndarray):
    """Left and right eigenvectors (complex, columns) of A = Z T Z^T for the
    selected pair members (wi > 0 at the first index of each 2x2 block), by dtrevc('B', 'S')."""
    n = T.shape[0]
    sel = np.asfortranarray(select.astype(np.intc))
    m = 2 * int(select.sum())
    VL, VR = np.zeros((n, m), order="F"), np.zeros((n, m), order="F")
    got, info = ctypes.c_int(0), ctypes.c_int(0)
    _call("dtrevc", "B", "S", sel, n, T, n, VL, n, VR, n, m, got, np.zeros(3 * n), info)
    if info.value != 0 or got.value != m:
        raise RuntimeError(f"dtrevc info {info.value}, {got.value} of {m} columns")
    # real storage of a pair: columns (Re, Im) of the vector of lambda = wr + i wi, wi > 0
    XL, XR = VL[:, 0::2] + 1j * VL[:, 1::2], VR[:, 0::2] + 1j * VR[:, 1::2]
    return Z @ XL, Z @ XR


# ------------------------------------------------------------- checks
def matched(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance of the optimal one-to-one matching of a and b."""
    cost = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(cost)
    return float(cost[r, c].max())


def pair_count(lam: np.ndarray, scale: float) -> int:
    return int(np.sum(lam.imag > PAIR_IM * scale))


def residual(A: np.ndarray, lam: np.ndarray, V: np.ndarray, left: bool) -> float:
    """max_j |A v - lambda v| / (|A|_1 |v|) (left: v^H A = lambda v^H)."""
    R = (A.T @ V.conj()).conj() - V * lam.conj() if left else A @ V - V * lam
    return float(np.max(np.linalg.norm(R, axis=0) / np.linalg.norm(V, axis=0)) / np.abs(A).sum(axis=0).max())


# ------------------------------------------------------------- timing
def routes(A: np.ndarray, checks: list) -> dict:
    """name -> function returning the eigenvalues; the selected route leaves
    its vectors in `checks`, to be checked outside the timing."""

    def schur_only():
        T, Z, wr, wi = real_schur(A)
        return wr + 1j * wi

    def schur_selected():
        T, Z, wr, wi = real_schur(A)
        lam = wr + 1j * wi
        select = wi > PAIR_IM * np.abs(lam).max()
        checks.append((lam[select], *selected_vectors(T, Z, select)))
        return lam

    return {
        "eigvals": lambda: sla.eigvals(A),
        "eig right": lambda: sla.eig(A, right=True)[0],
        "eig left+right": lambda: sla.eig(A, left=True, right=True)[0],
        "schur": schur_only,
        "schur + selected": schur_selected,
    }


def measure(A: np.ndarray, reps: int, threads: list[int]) -> dict:
    """Best time and last eigenvalues of each route, the order alternating between rounds."""
    checks: list = []
    todo = {name: (fn, 1) for name, fn in routes(A, checks).items()}
    todo.update({f"eigvals {t} threads": (lambda: sla.eigvals(A), t) for t in threads if t != 1})
    wall, cpu, lam = {}, {}, {}
    names = list(todo)
    for r in range(reps):
        for name in names if r % 2 == 0 else names[::-1]:
            fn, nt = todo[name]
            with threadpool_limits(nt):
                w0, c0 = time.perf_counter(), time.process_time()
                lam[name] = fn()
                w, c = time.perf_counter() - w0, time.process_time() - c0
            wall[name], cpu[name] = min(wall.get(name, np.inf), w), min(cpu.get(name, np.inf), c)
    mu, VL, VR = checks[-1]
    worst = max(residual(A, mu, VR, left=False), residual(A, mu, VL, left=True))
    return dict(wall=wall, cpu=cpu, lam=lam, residual=worst, selected=mu.size)


def main(argv=None) -> int:
    ap = parser(__doc__)
    ap.add_argument("--sizes", type=int, nargs="*", default=[500, 1000], help="particle numbers N")
    ap.add_argument("--steps", type=int, default=20, help="AQS steps of 1e-4 before measuring")
    ap.add_argument("--reps", type=int, default=3, help="rounds, alternating the order of the routes")
    ap.add_argument("--threads", type=int, nargs="*", default=[1], help="BLAS threads for eigvals (1 always)")
    args = ap.parse_args(argv)
    print("# dense LAPACK on A (1 BLAS thread unless said; shared machine: read the ratios)", flush=True)
    with threadpool_limits(1):
        for n in args.sizes:
            A = scaled_matrix(n, args.steps)
            out = measure(A, args.reps, args.threads)
            wall, cpu, lam0 = out["wall"], out["cpu"], out["lam"]["eigvals"]
            scale = np.abs(lam0).max()
            print(
                f"N = {n}, n = {A.shape[0]}, {pair_count(lam0, scale)} pairs (Im > {PAIR_IM:g} max|lambda|), "
                f"best of {args.reps}:",
                flush=True,
            )
            for name in wall:
                lam = out["lam"][name]
                err = matched(lam, lam0) / scale
                same = pair_count(lam, scale) == pair_count(lam0, scale)
                flag = "" if err < 1e-10 and same else "  MISMATCH"
                print(
                    f"  {name:22s} wall {wall[name]:7.2f} s ({wall[name] / wall['eigvals']:5.2f}x)   "
                    f"cpu {cpu[name]:7.2f} s ({cpu[name] / cpu['eigvals']:5.2f}x)   match {err:.1e}{flag}",
                    flush=True,
                )
            flag = "" if out["residual"] < 1e-10 else "  TOO LARGE"
            print(
                f"  selected: {out['selected']} left and right vectors, relative residual {out['residual']:.1e}{flag}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
