"""Spectrum of the stability matrix D = M^-1 K (docs/physics.md; paper §III, §V.B).

D is real and, with friction, non-symmetric: its eigenvalues lambda are real or
come in complex-conjugate pairs, and a pair lambda_r +- i lambda_i is an
oscillatory instability growing at omega_i = Im sqrt(lambda).

One entry point, `census(packing, band=None, near=None, k=None)`, answers
every question granstab asks of the spectrum (the whole of it, the k lowest,
the k nearest a shift, or a band of Re lambda) and says whether the answer is
complete. It works on one `StabilityProblem`: the reduced problem (degrees of
freedom whose row and column of K are both empty, rattlers and the free spins
of a frictionless scene, are exact zero modes and are dropped), its symmetric
scaling A = M^-1/2 K M^-1/2 = M^1/2 D M^-1/2 (the same eigenvalues; right
vectors u = M^-1/2 w; A is symmetric when K is), a bound of ||D||, the exact
null vectors of the two translations, and the complex-pair threshold, each
computed once.

Modules (one job each):
  problem    the reduced, scaled problem (StabilityProblem) and its
             shift-invert operator (granstab.linalg's ShiftInvert)
  threshold  the complex-pair threshold
  dense      LAPACK eigenvalues of the whole reduced D (small N)
  krylov     ARPACK / Krylov-Schur shift-invert, inverse-iteration eigenvectors
  slicing    spectrum slicing: every eigenvalue in a band of Re lambda, and
             its parts (slices, merge, determinant, inertia, plan, lowest)
  invariant  the slices' invariant subspaces (Schur vectors of their discs)
  certificate how completeness is proved (Certificate; the deflated Bendixson floor)
  census     the entry point
  result     the records (Spectrum), which eigenvalues are pairs, growth rates
  vectors    normalization and the paper's scalar product
  pair       one pair followed through nearby states (the bracketing probes)
  matching   a mode or pair recognised at the next state by subspace overlap
  checks     argument checks (granstab._arrays's validators, the matrix check of linalg)
"""

from .census import Census, census, pair_vectors
from .certificate import Certificate
from .dense import dense_spectrum
from .krylov import EigenPair, NearResult, eigenvector, eigs_near
from .problem import (
    PackingLike,
    ProblemSource,
    ReducedProblem,
    StabilityProblem,
    dynamical_norm1,
    force_scale,
    live_dofs,
    mass_vector,
    reduce_problem,
)
from .result import Spectrum, growth_rate
from .slicing import (
    ALPHA,
    GAMMA,
    Lowest,
    Slice,
    SliceIncompleteWarning,
    determinant_sign,
    lowest_by_slicing,
    parity_checks,
    slice_spectrum,
    symmetric_inertia,
)
from .threshold import EPS, ROUNDING_CONSTANT, SAFETY, complex_threshold, stored_threshold
from .vectors import overlap, scalar_product

__all__ = [
    "ALPHA",
    "EPS",
    "GAMMA",
    "ROUNDING_CONSTANT",
    "SAFETY",
    "Census",
    "Certificate",
    "EigenPair",
    "Lowest",
    "NearResult",
    "PackingLike",
    "ProblemSource",
    "ReducedProblem",
    "Slice",
    "SliceIncompleteWarning",
    "Spectrum",
    "StabilityProblem",
    "census",
    "complex_threshold",
    "dense_spectrum",
    "determinant_sign",
    "dynamical_norm1",
    "eigenvector",
    "eigs_near",
    "force_scale",
    "growth_rate",
    "live_dofs",
    "lowest_by_slicing",
    "mass_vector",
    "overlap",
    "pair_vectors",
    "parity_checks",
    "reduce_problem",
    "scalar_product",
    "slice_spectrum",
    "stored_threshold",
    "symmetric_inertia",
]
