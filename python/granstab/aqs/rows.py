"""The rows an AQS run adds to its file between two commits, in the run
file's columns (granstab.schema): one record and its pairs per step, one
event row and its probes per birth or death, and the states to store."""

from __future__ import annotations

from ..bracketing import summarize_event
from ..schema import (
    EVENT_COLUMNS,
    PAIR_COLUMNS,
    PROBE_COLUMNS,
    RECORD_COLUMNS,
    empty_table,
    event_state_name,
    probe_row,
)
from ..spectrum import growth_rate


def _append(table: dict, row: dict) -> None:
    if row.keys() != table.keys():
        raise AssertionError(f"row columns {sorted(row)} are not the table's {sorted(table)} (granstab.schema)")
    for k, v in row.items():
        table[k].append(v)


class PendingRows:
    """Rows produced since the last commit (RunFile.commit's tables and states)."""

    def __init__(self):
        self.clear()

    def clear(self):
        self.tables = {
            "records": empty_table(RECORD_COLUMNS),
            "pairs": empty_table(PAIR_COLUMNS),
            "events": empty_table(EVENT_COLUMNS),
            "probes": empty_table(PROBE_COLUMNS),
        }
        self.states = {}

    def add_step(self, step, p, r, census, tracker, t_shear, t_relax, t_bracket):
        z = p.contact_numbers()
        record = {
            "step": step,
            "gamma": p.gamma,
            "sigma_xy": p.shear_stress(),
            "pressure": p.pressure(),
            "z": float(z.mean()),
            "sliding": p.sliding_contacts(),
            "contacts": int(z.sum() // 2),
            "residual": r.max_force,
            "relax_iterations": r.iterations,
            "n_pairs": len(census.pairs),
            "max_omega_i": max((growth_rate(lam) for lam in census.pairs), default=0.0),
            "t_shear": t_shear,
            "t_relax": t_relax,
            "t_assembly": census.seconds_assembly,
            "t_spectrum": census.seconds_spectrum,
            "t_bracket": t_bracket,
        }
        _append(self.tables["records"], record)
        ids = {complex(t.lam): t.id for t in tracker.tracks}
        for lam in census.pairs:
            pair = {
                "step": step,
                "gamma": p.gamma,
                "track": ids.get(complex(lam), -1),
                "re": lam.real,
                "im": lam.imag,
                "omega_i": growth_rate(lam),
            }
            _append(self.tables["pairs"], pair)

    def add_event(self, kind, track_id, step, lo, hi, probes, g_step, state, index, precision=None):
        row = summarize_event(kind, track_id, step, lo, hi, probes, g_step, precision=precision).row()
        _append(self.tables["events"], {"index": index, **row})
        for pr in probes:
            _append(self.tables["probes"], probe_row(index, pr))
        if state is not None:
            self.states[event_state_name(index)] = (state.state, {"event": index, "kind": kind})
