"""The speed/accuracy trade of every knob, measured on one scene in one run
(`granstab tradeoffs`, docs/tradeoffs.md): for each knob (relaxation method
and tolerance, Verlet dt, AQS strain step, bracketing precision, census
method, kick amplitude) the cost of each setting and the error it buys
against the knob's reference, plus how far gamma_c of one event moves
between strain-step paths. `measure` runs it (granstab.tradeoffs.measure),
`write_report` writes the Markdown and the plots, `settings_table` the
README's table."""

from .measure import FULL, QUICK, Plan, measure
from .report import settings_table, write_report
from .result import Knob, Report, Setting

__all__ = ["FULL", "QUICK", "Knob", "Plan", "Report", "Setting", "measure", "settings_table", "write_report"]
