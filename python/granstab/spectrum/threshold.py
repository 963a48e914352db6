"""The complex-pair threshold: |Im lambda| above which an eigenvalue of D is
a genuine member of a complex pair rather than rounding or residual force."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._arrays import real_number
from ..errors import InvalidInput

EPS = float(np.finfo(float).eps)

#: c in the rounding term c * eps * ||D|| of complex_threshold: LAPACK's
#: backward error is a modest multiple of eps ||D|| (a low-degree polynomial of
#: the dimension in the worst case, far less in practice).
ROUNDING_CONSTANT = 100.0
#: factor between the estimated size of a spurious imaginary part and the threshold.
SAFETY = 10.0


def complex_threshold(
    norm_D: float,
    max_force: float = 0.0,
    force_scale: float | None = None,
    *,
    accuracy: float = 0.0,
    safety: float = SAFETY,
    rounding: float = ROUNDING_CONSTANT,
) -> float:
    """|Im lambda| above which an eigenvalue counts as a member of a genuine
    complex pair:

        tau = safety * ||D|| * ( max(rounding * eps, accuracy) + max_force / force_scale )

    Derivation. A computed spectrum is the exact spectrum of a perturbed matrix
    D + E, and an eigenvalue moves by about kappa ||E|| (kappa its condition
    number, 1 for normal matrices): a real eigenvalue can acquire an imaginary
    part only of that size (two real eigenvalues closer than ||E|| may collide
    into a spurious pair with |Im| <~ ||E||). Two sources of E:
      (a) rounding: LAPACK's QR algorithm is backward stable, ||E|| = c eps ||D||
          with c a modest function of the dimension (`rounding`, 100); an
          iterative solver converged to a relative eigenvalue accuracy
          `accuracy` contributes accuracy * ||D|| instead when that is larger.
      (b) the residual force: the state is an equilibrium only to max|f|. The
          exact equilibrium nearby differs by a displacement that changes the
          contact forces by about max|f|, i.e. each contact's force and
          stiffness by the relative amount max|f| / F (F the typical contact
          force, e.g. the median |F_n|; Hertz stiffness ~ F^(1/3) changes even
          less). So the D of the exact equilibrium differs from ours by about
          (max_force / force_scale) ||D||.
    The sum of both is the size of a spurious |Im|; `safety` (10) covers the
    order-one factors (kappa of the modes involved, the ratio of a contact's
    stiffness change to its force change, norm estimates). Near an exceptional
    point (a pair being born, §III.C) kappa diverges and |Im| grows as the
    square root of the perturbation: there the classification of a pair with
    |Im| within about sqrt(tau ||D||) is intrinsically uncertain.

    norm_D: a bound of ||D||_2 (the solvers use sqrt(||A||_1 ||A||_inf) of the
    scaled matrix); max_force: max_i |f_i| of the state (0 to ignore);
    force_scale: the typical contact force (required when max_force > 0).
    Monotone: increasing in norm_D and max_force, decreasing in force_scale.
    """
    norm_D = real_number("norm_D", norm_D, minimum=0.0)
    max_force = real_number("max_force", max_force, minimum=0.0)
    accuracy = real_number("accuracy", accuracy, minimum=0.0)
    safety = real_number("safety", safety, positive=True)
    rounding = real_number("rounding", rounding, minimum=0.0)
    if force_scale is None:
        if max_force > 0:
            raise InvalidInput(
                f"force_scale: required when max_force > 0 (e.g. the median contact force), got None with max_force {max_force}"
            )
        relative_force = 0.0
    else:
        force_scale = real_number("force_scale", force_scale, positive=True)
        relative_force = max_force / force_scale
    return safety * norm_D * (max(rounding * EPS, accuracy) + relative_force)


#: complex_threshold's relative size in equilibrium states of AQS runs (the
#: residual-force term), used for spectra stored without their state.
STORED_RELATIVE = 1e-9


def stored_threshold(eigenvalues: ArrayLike) -> float:
    """The complex-pair threshold of a spectrum kept without its state (along a
    trajectory, where no equilibrium residual applies): STORED_RELATIVE
    max |lambda|."""
    lam = np.asarray(eigenvalues)
    return STORED_RELATIVE * max(float(np.abs(lam).max()) if lam.size else 1.0, 1e-300)
