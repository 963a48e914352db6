"""Growth of a kicked pair (paper §VI, §VII; docs/physics.md §5, §6).

rates          predictions: omega_i = Im sqrt(lambda), the damped rate and
               threshold (scalar, and the quadratic pencil of translation-only damping)
linear_theory  the linear-theory form of M, A, P - P(0), fitted by least squares
envelope       the envelope method (local maxima), the cross-check
fit            fit_growth: window, error bar, goodness of fit, verdict
oscillation    phase and depth of M's, A's oscillation: fitted, and predicted for a pair kick
phases         end of growth, plateau and second instability of M(t)
"""

from .envelope import EnvelopeFit, find_maxima
from .fit import GrowthFit, fit_growth
from .oscillation import Oscillation, fitted_oscillation, kicked_oscillation
from .phases import Phases, growth_phases
from .rates import damped_growth, pencil_growth, pencil_root, pencil_threshold, undamped_growth

__all__ = [
    "EnvelopeFit",
    "GrowthFit",
    "Oscillation",
    "Phases",
    "damped_growth",
    "find_maxima",
    "fit_growth",
    "fitted_oscillation",
    "growth_phases",
    "kicked_oscillation",
    "pencil_growth",
    "pencil_root",
    "pencil_threshold",
    "undamped_growth",
]
