"""granstab reproduce: the paper's Figs. 1-12 and a Markdown report from one command.

The pipeline has two halves:

* computation (granstab.reproduce.stages): AQS runs with bracketed events
  (granstab.aqs), a dense N = 10 scan with full eigenvectors (Fig. 2), a
  fine strain scan across one pair's life (Fig. 3), Newtonian and damped
  dynamics after a kick along the dominant pair (Figs. 5-11), and AQS with
  the three contact laws (Fig. 12). Every stage writes its results into the
  output directory (AQS run files, trajectory HDF5 files, scan HDF5 files);
* measurement and drawing (granstab.reproduce.figures, .report): every number
  of the report and every PNG is made from those files only, so
  `--from-existing` redraws everything (and recomputes only what is missing).

Presets (granstab.reproduce.presets): "quick" (N = 10-64, minutes), "full"
(the paper's N = 500, mu = 10 and 0.5, long dynamics), and "tiny" (the test
suite's, N <= 24, seconds). Seeds and every parameter are fixed by the
preset: the same command gives the same report numbers (timings aside).

The modules import one way only: presets <- runs <- stages, figures <- report
<- pipeline <- command <- this package.
"""

from __future__ import annotations

from .command import configure_parser, run_command
from .pipeline import compute, reproduce
from .presets import FIGURES, FILES, PRESETS, Preset, SceneSpec

__all__ = [
    "FIGURES",
    "FILES",
    "PRESETS",
    "Preset",
    "SceneSpec",
    "compute",
    "configure_parser",
    "reproduce",
    "run_command",
]
