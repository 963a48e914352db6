"""Fill-reducing orders for the static-pivot LU of granstab.linalg:
nested dissection of the A + A^T pattern by METIS (through pymetis)."""

from __future__ import annotations

import numpy as np
import pymetis
import scipy.sparse as sp

from .factorization import SparseMatrix, checked_matrix


def _node_groups(S: sp.csr_matrix) -> np.ndarray:
    """Group index of each row of the pattern S (with its diagonal): rows
    with the same columns share a group (the 3 DOFs of a particle). Rows are
    compared by a random 64-bit hash of their columns: a collision would only
    merge two unrelated rows into one node, a poorer order but a valid one."""
    n = S.shape[0]
    weights = np.random.default_rng(12345).integers(1, 2**63, size=n, dtype=np.uint64)
    with np.errstate(over="ignore"):
        key = np.add.reduceat(weights[S.indices], S.indptr[:-1]) + np.diff(S.indptr).astype(np.uint64)
    return np.unique(key, return_inverse=True)[1].ravel()


def metis_order(A: SparseMatrix, merge_rows: bool = True) -> np.ndarray:
    """Nested-dissection order p of the pattern of A + A^T (METIS NodeND):
    A[p][:, p] has a small Cholesky-like fill. merge_rows: order the graph
    of groups of rows with identical patterns (see _node_groups) and keep
    each group together; otherwise the graph of the rows themselves."""
    return _metis_order(checked_matrix("A", A), merge_rows)


def _metis_order(A: sp.csr_matrix, merge_rows: bool) -> np.ndarray:
    n = A.shape[0]
    S = A.copy()
    S.data[:] = 1.0
    S = (S + S.T + sp.identity(n, format="csr")).tocsr()
    group = _node_groups(S) if merge_rows else np.arange(n)
    ngroups = int(group.max()) + 1
    C = sp.csr_matrix((np.ones(n), (group, np.arange(n))), shape=(ngroups, n))
    G = (C @ S @ C.T).tocsr()
    G.setdiag(0)
    G.eliminate_zeros()
    G.sort_indices()
    if G.nnz == 0:  # no edges: any order is fill-free
        node_perm = np.arange(ngroups)
    else:
        opts = pymetis.Options()
        opts.seed = 1  # METIS is deterministic for a given seed
        adjacency = pymetis.CSRAdjacency(G.indptr.astype(np.int32), G.indices.astype(np.int32))
        node_perm = np.asarray(pymetis.nested_dissection(adjacency, options=opts)[0])
    rank = np.empty(ngroups, dtype=np.int64)
    rank[node_perm] = np.arange(ngroups)
    return np.argsort(rank[group], kind="stable")
