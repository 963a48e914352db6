"""The contact-laws stage (Fig. 12): AQS with the harmonic model under the
smooth and the abrupt Coulomb law, the abrupt law on the smooth law's
states with the cause of its pairs (stages.abrupt), and a kick of the
harmonic model's dominant pair."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

import numpy as np

from ...dynamics import kick, kick_direction
from ...packing import Packing
from ...prepare import random_packing
from ...progress import Stages
from ...spectrum import dense_spectrum, eigenvector
from ...state import PackingState
from ...storage import open_file
from ..pairs import longest_lived, pair_life
from ..presets import FILES, Preset, law_runs
from ..runs import follow_with_bar, relax_to_tol, strain_step
from .abrupt import CapCause, cap_cause, cap_cause_at

HARMONIC_KICK_MIN_TIME = 200.0  # the harmonic kick is followed at least this long


@dataclass(frozen=True)
class LawScan:
    """One contact law along its AQS scan: the strains, the number of complex
    pairs and the largest omega_i at each; for the smooth law also the pairs
    of the abrupt law on the same states, max|Im lambda| / max|lambda| and
    every eigenvalue of D at each strain (Fig. 12(a) follows one pair);
    for the abrupt law's states (the smooth law's: on the same states) the
    cause of their pairs (CapCause)."""

    gamma: np.ndarray
    counts: np.ndarray
    max_omega_i: np.ndarray
    im_rel: np.ndarray
    on_same: np.ndarray
    spectra: np.ndarray  # (strains, 3N) for the harmonic smooth law, else empty
    thresholds: np.ndarray  # the complex-pair threshold of each of those spectra
    cause: CapCause | None


@dataclass(frozen=True)
class KickState:
    """The harmonic smooth scan's state to kick: the best (slow, largest omega_i) pair's step."""

    key: tuple  # (slow enough, omega_i): the larger the better
    step: int
    state: PackingState


def _im_rel(spectrum) -> float:
    return float(np.abs(spectrum.eigenvalues.imag).max() / np.abs(spectrum.eigenvalues).max())


def _kick_candidate(p, pairs, step: int, preset: Preset) -> KickState | None:
    if not pairs.size:
        return None
    w = np.sqrt(pairs)
    kk = int(np.argmax(w.imag))
    ok = w[kk].imag / w[kk].real <= preset.max_ratio
    return KickState((ok, float(w[kk].imag)), step, p.state)


def _scan_law(name: str, model, abrupt, preset: Preset, bar) -> tuple[LawScan, KickState | None, list]:
    """The scan of one law (LawScan), its best state to kick and, for the
    smooth law, its state at every strain (Fig. 12(a) resolves a collision from them)."""
    sc = preset.laws
    p = random_packing(sc.n, phi=sc.phi, seed=sc.seed, model=model)
    relax_to_tol(p)
    counts, on_same, im_rel, omax, gam, spectra, thresholds, cause = [], [], [], [], [], [], [], []
    best, states = None, []
    for s in range(sc.steps + 1):
        if s:
            p = strain_step(p, sc.dgamma)
        S = dense_spectrum(p)
        pr = S.pairs
        counts.append(pr.size)
        gr = S.growth_rates
        omax.append(float(gr.max()) if gr.size else 0.0)
        gam.append(p.gamma)
        if name == "harmonic_smooth":
            qa = Packing(p.positions, p.radii, p.box_side, p.gamma, model=abrupt, angles=p.angles, contacts=p.contacts)
            Sa = dense_spectrum(qa, max_force=0.0)
            on_same.append(Sa.pairs.size)
            im_rel.append(_im_rel(Sa))
            cause.append(cap_cause_at(qa, Sa.pairs.size, max_force=0.0))
            spectra.append(S.eigenvalues)
            thresholds.append(S.threshold)
            states.append(p.state)
            cand = _kick_candidate(p, pr, s, preset)
            if cand is not None and (best is None or cand.key > best.key):
                best = cand
        elif name == "harmonic_abrupt":
            im_rel.append(_im_rel(S))
            cause.append(cap_cause_at(p, pr.size, max_force=None))
        bar.update(1, postfix=f"{name} gamma={p.gamma:.5f}")
    spec = np.array(spectra) if spectra else np.zeros((0, 0), complex)
    scan = LawScan(
        np.array(gam),
        np.array(counts),
        np.array(omax),
        np.array(im_rel),
        np.array(on_same),
        spec,
        np.array(thresholds),
        cap_cause(cause) if cause else None,
    )
    return scan, best, states


@dataclass(frozen=True)
class CollisionScan:
    """Fig. 12(a): every eigenvalue of D at `refine` + 1 strains across the one
    step of the harmonic smooth scan in which its longest-lived pair is born
    (or dies), by `refine` substeps from the scan's state at `step`."""

    step: int
    gamma: np.ndarray
    spectra: np.ndarray
    thresholds: np.ndarray


def _collision_scan(state, step: int, model, preset: Preset, bar) -> CollisionScan:
    p = Packing.from_state(state, model)
    h = preset.laws.dgamma / preset.fig12_refine
    gam, spectra, thresholds = [], [], []
    for k in range(preset.fig12_refine + 1):
        if k:
            p = strain_step(p, h)
        S = dense_spectrum(p)
        gam.append(p.gamma)
        spectra.append(S.eigenvalues)
        thresholds.append(S.threshold)
        bar.update(1, postfix=f"collision gamma={p.gamma:.6f}")
    return CollisionScan(step, np.array(gam), np.array(spectra), np.array(thresholds))


def _collision_scans(scan: LawScan, states: list, model, preset: Preset, bar) -> dict:
    """The birth and the death of the harmonic smooth scan's longest-lived
    pair, each resolved over its step (where they fall inside the scan)."""
    found = longest_lived(scan.spectra, scan.thresholds)
    if found is None:
        return {}
    first, last, _ = pair_life(scan.spectra, scan.thresholds, *found)
    out = {}
    if first > 0:
        out["birth"] = _collision_scan(states[first - 1], first - 1, model, preset, bar)
    if last + 1 < len(states):
        out["death"] = _collision_scan(states[last], last, model, preset, bar)
    return out


def _harmonic_kick(best: KickState, smooth, preset: Preset, out: str, prog: Stages) -> dict:
    """Kick the dominant pair at `best`, follow it; the attributes laws.h5 records of it."""
    p = Packing.from_state(best.state, smooth)
    S = dense_spectrum(p)
    lam0 = S.pairs[int(np.argmax(S.growth_rates))]
    ep = eigenvector(p, None, lam0)
    om = np.sqrt(ep.value)
    q = p.copy()
    kick(q, kick_direction(p, ep.value, ep.right), preset.kick_amplitude)
    T = float(np.clip(preset.laws_follow_factor / om.imag, HARMONIC_KICK_MIN_TIME, preset.t_long_max))
    tr = follow_with_bar(prog, "harmonic kick", q, T, record_every=preset.record_interval(om.real), full_every=10)
    tr.save(os.path.join(out, FILES["harmonic"]))
    prog.say(f"  harmonic kick at step {best.step}: omega_i = {om.imag:.4e}, followed for {T:.0f}")
    return dict(kick_step=best.step, kick_gamma=p.gamma, lam_re=ep.value.real, lam_im=ep.value.imag)


def stage_laws(preset: Preset, prog: Stages, out: str) -> None:
    """AQS of the harmonic model with the smooth law and with the abrupt law
    (own paths), and the abrupt law on the smooth law's states (same
    positions and histories), each abrupt-law state with the cause of its
    pairs; the birth and death of the smooth law's longest-lived pair
    resolved over their steps; a kick of the harmonic model's dominant pair."""
    sc = preset.laws
    runs = law_runs(preset)
    smooth, abrupt = dict(runs)["harmonic_smooth"], dict(runs)["harmonic_abrupt"]
    res, best, collisions = {}, None, {}
    total = len(runs) * (sc.steps + 1) + 2 * (preset.fig12_refine + 1)
    bar = prog.bar(total, "scans of the contact laws", unit="strain", whole=False)
    for name, model in runs:
        scan, found, states = _scan_law(name, model, abrupt, preset, bar)
        res[name] = scan
        if name == "harmonic_smooth":
            best, collisions = found, _collision_scans(scan, states, smooth, preset, bar)
        counts = scan.counts
        prog.say(f"  {name}: pairs at {np.count_nonzero(counts)} of {len(counts)} strains, max {max(counts)}")
    bar.close()
    with open_file(os.path.join(out, FILES["laws"]), "w") as f:
        f.attrs.update({k: v for k, v in dataclasses.asdict(sc).items()})
        for name, scan in res.items():
            g = f.create_group(name)
            for k, v in dataclasses.asdict(scan).items():
                if isinstance(v, dict):  # a record of its own (the cause): a subgroup
                    g.create_group(k).update(v)
                elif v is not None:
                    g[k] = v
        for name, c in collisions.items():
            f.create_group(f"collisions/{name}").update(dataclasses.asdict(c))
        if best is not None:
            f.attrs.update(_harmonic_kick(best, smooth, preset, out, prog))
