"""The paper's linearization against the exact K over the whole main AQS
run: at every step (a bit-identical replay of the run) the complex pairs of
D from both (dense LAPACK, the same threshold), into linearization.h5."""

from __future__ import annotations

import numpy as np

from ...progress import Stages
from ...spectrum import census, growth_rate
from ...storage import open_file
from ..runs import read_run, replay_steps


def _matched_change(exact: np.ndarray, paper: np.ndarray) -> np.ndarray:
    """For each exact pair, |omega_i of the nearest paper pair / its omega_i - 1| (nan: the paper has none)."""
    if not exact.size:
        return np.zeros(0)
    if not paper.size:
        return np.full(exact.size, np.nan)
    near = paper[np.argmin(np.abs(exact[:, None] - paper[None, :]), axis=1)]
    return np.abs(growth_rate(near) / growth_rate(exact) - 1.0)


def stage_linearization(main_path: str, path: str, prog: Stages) -> None:
    """Every step of the main run: the pairs of D with the exact K and with
    the paper's linearization, and the change of omega_i of each exact pair."""
    steps = len(read_run(main_path)["records"]["gamma"])
    cols: dict[str, list] = {k: [] for k in ("gamma", "exact", "paper", "max_exact", "max_paper", "identical")}
    pairs: dict[str, list] = {"step": [], "lam": [], "change": []}
    paper_pairs: dict[str, list] = {"step": [], "lam": []}
    with prog.bar(steps, "steps with both linearizations", unit="step") as bar:
        for step, p, same in replay_steps(main_path):
            exact = census(p, method="dense").pairs
            paper = census(p, method="dense", linearization="paper").pairs
            cols["gamma"].append(p.gamma)
            cols["exact"].append(exact.size)
            cols["paper"].append(paper.size)
            cols["max_exact"].append(float(growth_rate(exact).max()) if exact.size else 0.0)
            cols["max_paper"].append(float(growth_rate(paper).max()) if paper.size else 0.0)
            cols["identical"].append(same)
            pairs["step"] += [step] * exact.size
            pairs["lam"] += list(exact)
            pairs["change"] += list(_matched_change(exact, paper))
            paper_pairs["step"] += [step] * paper.size
            paper_pairs["lam"] += list(paper)
            bar.update(1)
    with open_file(path, "w") as f:
        for k, v in cols.items():
            f[k] = np.array(v)
        for group, values in (("exact_pairs", pairs), ("paper_pairs", paper_pairs)):
            g = f.create_group(group)
            for k, v in values.items():
                g[k] = np.array(v, dtype=complex if k == "lam" else float)
    differ = int(np.sum(np.array(cols["exact"]) != np.array(cols["paper"])))
    prog.say(f"  linearization: pair counts differ at {differ} of {steps} steps")
