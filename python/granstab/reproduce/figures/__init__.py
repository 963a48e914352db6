"""The paper's Figs. 1-12 from the files the stages write. Each figure's
module has a `measure(out, preset)` that reads only those files and returns
a frozen record of what the figure shows, a `draw(measurement, out)` that
only plots it (DIR/figNN_*.png), a `describe(measurement, preset)` with the
report's lines, and `figN(out, preset)`, the three in turn, returning the
FigureResult the report reads."""

from __future__ import annotations

from .birth import fig1
from .common import FigureResult
from .contact_laws import fig12
from .contacts import fig9
from .damping import fig11
from .growth import fig6
from .long_time import fig7
from .pair_scan import fig3
from .pressures import fig10
from .scalar_products import fig2
from .spiral import fig5
from .square_root import fig4
from .trajectory_spectrum import fig8

MAKERS = {
    1: fig1,
    2: fig2,
    3: fig3,
    4: fig4,
    5: fig5,
    6: fig6,
    7: fig7,
    8: fig8,
    9: fig9,
    10: fig10,
    11: fig11,
    12: fig12,
}
"""Figure number -> the function that measures, draws and describes it."""

__all__ = ["MAKERS", "FigureResult"]
