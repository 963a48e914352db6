"""The contact-laws stage (Fig. 12): AQS with the harmonic model under the
smooth and the abrupt Coulomb law, the abrupt law on the smooth law's
states, and a kick of the harmonic model's dominant pair."""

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
from ..presets import FILES, Preset, law_runs
from ..runs import follow_with_bar, relax_to_tol, strain_step

HARMONIC_KICK_MIN_TIME = 200.0  # the harmonic kick is followed at least this long


@dataclass(frozen=True)
class LawScan:
    """One contact law along its AQS scan: the strains, the number of complex
    pairs and the largest omega_i at each; for the smooth law also the pairs
    of the abrupt law on the same states, max|Im lambda| / max|lambda| and
    every eigenvalue of D at each strain (Fig. 12(a) follows one pair)."""

    gamma: np.ndarray
    counts: np.ndarray
    max_omega_i: np.ndarray
    im_rel: np.ndarray
    on_same: np.ndarray
    spectra: np.ndarray  # (strains, 3N) for the harmonic smooth law, else empty
    thresholds: np.ndarray  # the complex-pair threshold of each of those spectra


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


def _scan_law(name: str, model, abrupt, preset: Preset, bar) -> tuple[LawScan, KickState | None]:
    sc = preset.laws
    p = random_packing(sc.n, phi=sc.phi, seed=sc.seed, model=model)
    relax_to_tol(p)
    counts, on_same, im_rel, omax, gam, spectra, thresholds = [], [], [], [], [], [], []
    best = None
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
            spectra.append(S.eigenvalues)
            thresholds.append(S.threshold)
            cand = _kick_candidate(p, pr, s, preset)
            if cand is not None and (best is None or cand.key > best.key):
                best = cand
        elif name == "harmonic_abrupt":
            im_rel.append(_im_rel(S))
        bar.update(1, postfix=f"{name} gamma={p.gamma:.5f}")
    spec = np.array(spectra) if spectra else np.zeros((0, 0), complex)
    scan = LawScan(
        np.array(gam), np.array(counts), np.array(omax), np.array(im_rel), np.array(on_same), spec, np.array(thresholds)
    )
    return scan, best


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
    positions and histories); a kick of the harmonic model's dominant pair."""
    sc = preset.laws
    runs = law_runs(preset)
    smooth, abrupt = dict(runs)["harmonic_smooth"], dict(runs)["harmonic_abrupt"]
    res, best = {}, None
    bar = prog.bar(len(runs) * (sc.steps + 1), "scans of the contact laws", unit="strain", whole=False)
    for name, model in runs:
        scan, found = _scan_law(name, model, abrupt, preset, bar)
        res[name] = scan
        best = found if name == "harmonic_smooth" else best
        counts = scan.counts
        prog.say(f"  {name}: pairs at {np.count_nonzero(counts)} of {len(counts)} strains, max {max(counts)}")
    bar.close()
    with open_file(os.path.join(out, FILES["laws"]), "w") as f:
        f.attrs.update({k: v for k, v in dataclasses.asdict(sc).items()})
        for name, scan in res.items():
            g = f.create_group(name)
            for k, v in dataclasses.asdict(scan).items():
                g[k] = v
        if best is not None:
            f.attrs.update(_harmonic_kick(best, smooth, preset, out, prog))
