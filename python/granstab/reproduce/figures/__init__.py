"""The paper's Figs. 1-12 from the files the stages write: each figure reads
only those files, measures the numbers the report quotes, draws
DIR/figNN_*.png and returns a FigureResult."""

from __future__ import annotations

from .aftermath import fig8, fig9, fig10, fig11
from .aqs import fig1, fig2, fig3, fig4
from .common import FigureResult
from .kick import fig5, fig6, fig7
from .laws import fig12

ALL = [fig1, fig2, fig3, fig4, fig5, fig6, fig7, fig8, fig9, fig10, fig11, fig12]

__all__ = ["ALL", "FigureResult"]
