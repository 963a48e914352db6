"""The paper's Figs. 1-12 from the files the stages write. Each figure's
module has a `measure(out, preset)` that reads only those files and returns
a frozen record of what the figure shows, a `draw(measurement, out)` that
only plots it (DIR/figNN_*.png), a `describe(measurement, preset)` with the
report's lines and PAPER, what the paper shows; `make_figure` runs the
three in turn and returns the FigureResult the report reads."""

from __future__ import annotations

from . import (
    birth,
    contact_laws,
    contacts,
    damping,
    growth,
    long_time,
    pair_scan,
    pressures,
    scalar_products,
    spiral,
    square_root,
    trajectory_spectrum,
)
from .common import FigureResult, make_figure

MODULES = {
    1: birth,
    2: scalar_products,
    3: pair_scan,
    4: square_root,
    5: spiral,
    6: growth,
    7: long_time,
    8: trajectory_spectrum,
    9: contacts,
    10: pressures,
    11: damping,
    12: contact_laws,
}
"""Figure number -> its module (measure, draw, describe, PAPER)."""

__all__ = ["MODULES", "FigureResult", "make_figure"]
