"""The ensemble's onset statistics on synthetic run tables whose truth is
known (no simulation): Kaplan-Meier medians of exponential onsets censored
at a chosen gamma_max, their bands and bootstrap errors against analytic
values, the finite-size exponent against the b it was generated with, the
order of groups, and the report's numbers against summary.h5."""

import math
import re

import h5py
import numpy as np
import pytest
from scipy import stats

from granstab.ensemble import onset
from granstab.ensemble.bootstrap import bootstrap, counts, generator
from granstab.ensemble.report import number, with_error, write_report
from granstab.ensemble.summary import Group, compute, in_parameter_order, scaling, varying, write
from granstab.ensemble.sweep import group_hash

LN2 = math.log(2.0)


def exponential_onsets(rng, runs: int, median: float, gamma_max: float) -> onset.Onsets:
    """First-birth strains of rate ln2 / median, censored at gamma_max."""
    t = rng.exponential(median / LN2, runs)
    born = t < gamma_max
    return onset.Onsets(np.where(born, t, gamma_max), born)


def censoring_at(median: float, fraction: float) -> float:
    """The gamma_max that censors `fraction` of exponential onsets."""
    return median * math.log(1.0 / fraction) / LN2


def test_resampled_product_limit_equals_scipys_kaplan_meier():
    rng = np.random.default_rng(1)
    obs = exponential_onsets(rng, 30, 1.0, censoring_at(1.0, 0.35))
    c = counts(obs.runs, np.random.default_rng(5), 300)
    fast = {q: onset.resampled_quantile(obs, c, q) for q in (0.25, 0.5, 0.75)}
    for r, row in enumerate(c):
        idx = np.repeat(np.arange(obs.runs), row)
        sf = stats.ecdf(
            stats.CensoredData(uncensored=obs.strain[idx][obs.born[idx]], right=obs.strain[idx][~obs.born[idx]])
        ).sf
        for q, values in fast.items():
            below = np.flatnonzero(sf.probabilities <= 1 - q + 1e-12)
            want = sf.quantiles[below[0]] if below.size else np.nan
            assert values[r] == want or (np.isnan(values[r]) and np.isnan(want)), (r, q)
    assert np.isnan(fast[0.75]).any() and np.isfinite(fast[0.75]).any()  # both kinds of resample are compared


@pytest.mark.parametrize("runs,censored", [(10, 0.2), (50, 0.2), (100, 0.4)])
def test_median_band_covers_the_true_median_in_90_percent_of_200_ensembles(runs, censored):
    """An upper end past gamma_max (NaN: S's band never falls to 1/2) is
    open; most bands here are closed."""
    rng = np.random.default_rng(2)
    median, covered, closed = 2e-3, 0, 0
    for _ in range(200):
        km = onset.kaplan_meier(exponential_onsets(rng, runs, median, censoring_at(median, censored)))
        lo, hi = km.quantile(0.5, "low"), km.quantile(0.5, "high")
        closed += math.isfinite(hi)
        covered += lo <= median and (math.isnan(hi) or median <= hi)
    assert covered >= 0.90 * 200, covered
    assert closed >= 0.6 * 200, closed


def test_bootstrap_error_of_a_median_equals_the_analytic_one():
    """Exponential onsets (rate 1) censored at 40 %: no run is censored
    before the median m = ln 2, so Greenwood's asymptotic variance of S(m)
    is S(m)^2 (e^m - 1) / n = 1 / (4n) and the median's standard error
    sqrt(1 / 4n) / f(m) = 1 / sqrt(n) (f(m) = 1/2). The bootstrap error of
    one sample scatters as n^-1/4 around it: the mean of 20 is compared."""
    rng, n = np.random.default_rng(3), 400
    errors, medians = [], []
    for k in range(20):
        obs = exponential_onsets(rng, n, LN2, censoring_at(LN2, 0.4))
        s, _, _ = onset.statistics(obs, generator(k))
        errors.append(s["gamma_c1_survival_median_err"])
        medians.append(s["gamma_c1_survival_median"])
    assert np.mean(errors) == pytest.approx(1 / math.sqrt(n), rel=0.1)
    assert np.std(medians, ddof=1) == pytest.approx(1 / math.sqrt(n), rel=0.4)  # the truth, from 20 samples


def test_forty_percent_censored_median_within_5_percent_where_the_mean_of_births_is_not():
    rng, true_median = np.random.default_rng(4), 3e-3
    obs = exponential_onsets(rng, 2000, true_median, censoring_at(true_median, 0.4))
    assert obs.censored_fraction == pytest.approx(0.4, abs=0.03)
    s, _, _ = onset.statistics(obs, generator(0), resamples=200)
    km_off = abs(s["gamma_c1_survival_median"] / true_median - 1)
    true_mean = true_median / LN2
    mean_off = abs(obs.strain[obs.born].mean() / true_mean - 1)  # what the summary reported before
    assert km_off < 0.05
    assert mean_off > 0.5 and mean_off > 5 * km_off
    assert s["gamma_c1_survival_median_lo"] < true_median < s["gamma_c1_survival_median_hi"]


def _group(n: int, obs: onset.Onsets, rng, resamples: int = 200, **protocol) -> Group:
    scene, proto = {"n": n, "phi": 0.86, "seed": 0}, {"dgamma": 1e-4, **protocol}
    g = Group(group_hash(scene, proto), scene, proto)
    g.stats, g.survival, g.replicates["gamma_c1_survival_median"] = onset.statistics(obs, rng, resamples)
    return g


def test_scaling_exponent_within_its_quoted_error_in_68_percent_of_trials():
    """Medians A N^b with b = -0.5 at N = 16..128, 10 runs each, the
    smallest N 40 % censored: the fit of scaling() against the truth."""
    rng, ns, b = np.random.default_rng(6), (16, 32, 64, 128), -0.5
    gamma_max = censoring_at(0.02 * 16**b, 0.4)
    hits, trials = 0, 0
    for _ in range(600):
        groups = [_group(n, exponential_onsets(rng, 10, 0.02 * n**b, gamma_max), rng) for n in ns]
        (fit,) = scaling(groups)
        trials += 1
        hits += abs(fit["exponent"] - b) <= fit["exponent_err"]
    assert 0.68 <= hits / trials <= 0.85, hits / trials


def test_more_than_half_censored_median_is_nan_with_a_warning_giving_the_gamma_max_needed():
    obs = onset.Onsets([1e-3, 2e-3, 4e-3, 4e-3, 4e-3, 4e-3], [True, True, False, False, False, False])
    s, _, _ = onset.statistics(obs, generator(0))
    assert s["censored_fraction"] == pytest.approx(4 / 6) and np.isnan(s["gamma_c1_survival_median"])
    assert s["gamma_c1_survival_q25"] == 2e-3  # S falls to 4/6 at the second birth
    rate = 2 / obs.strain.sum()
    text = onset.censoring_warning("N = 16", obs, s)
    assert "4 of 6 runs" in text and f"{math.log(4) / rate:.2g}" in text and "0.004" in text
    half = onset.Onsets([1e-3, 2e-3, 3e-3, 4e-3, 4e-3, 4e-3], [True, True, True, False, False, False])
    s, _, _ = onset.statistics(half, generator(0))
    assert s["gamma_c1_survival_median"] == 3e-3 and onset.censoring_warning("x", half, s) is None
    none = onset.Onsets([4e-3] * 3, [False] * 3)
    s, _, _ = onset.statistics(none, generator(0))
    assert "at least" in onset.censoring_warning("x", none, s)


def test_bootstrap_error_of_a_pooled_median_over_runs_is_the_analytic_one():
    """The exponents' median: events N(0.5, 0.01) pooled over runs of 0-9
    events; the median of M normal values has error sqrt(pi / 2) 0.01 /
    sqrt(M)."""
    rng, ratios = np.random.default_rng(7), []
    for k in range(10):
        runs = [rng.normal(0.5, 0.01, rng.integers(0, 10)) for _ in range(150)]
        m = sum(r.size for r in runs)
        err = bootstrap(runs, lambda xs: np.median(np.concatenate(xs)), resamples=400, seed=k)
        ratios.append(err / (math.sqrt(math.pi / 2) * 0.01 / math.sqrt(m)))
    assert np.mean(ratios) == pytest.approx(1.0, rel=0.12)


def test_groups_are_listed_in_parameter_order():
    rng = np.random.default_rng(8)
    obs = exponential_onsets(rng, 4, 1e-3, 4e-3)
    groups = [_group(n, obs, rng, 10, mu=mu) for n, mu in ((64, 1.0), (16, 10.0), (32, 1.0), (16, 1.0))]
    assert [(g.scene["n"], g.protocol["mu"]) for g in in_parameter_order(groups)] == [
        (16, 1.0),
        (16, 10.0),
        (32, 1.0),
        (64, 1.0),
    ]


@pytest.mark.parametrize(
    "v,err,text",
    [
        (0.5, 0.029, "0.500 ± 0.029"),
        (0.0021, 0.00031, "2.10e-03 ± 3.1e-04"),
        (1234.5, 56, "1234 ± 56"),
        (3.14159, 0, "3.14"),
    ],
)
def test_numbers_to_two_significant_digits_of_their_error(v, err, text):
    assert with_error(v, err) == text


def _fake_run(n: int, seed: int, gamma_c1: float | None, gamma_max: float, steps: int = 8) -> dict:
    """A finished run's RunFile.read() as summary.compute reads it."""
    gamma = np.linspace(0.0, gamma_max, steps + 1)
    ones = np.ones(steps + 1)
    kind = np.array([0] if gamma_c1 is not None else [], int)
    return {
        "scene": {"n": n, "phi": 0.86, "seed": seed},
        "protocol": {"dgamma": gamma_max / steps, "gamma_max": gamma_max},
        "records": {
            "gamma": gamma,
            "sigma_xy": gamma * 2,
            "pressure": ones,
            "z": 4 * ones,
            "contacts": 40 * ones,
            "sliding": ones,
            "n_pairs": ones,
            "max_omega_i": ones,
        },
        "events": {
            "kind": kind,
            "gamma_c": np.array([gamma_c1] if gamma_c1 is not None else [], float),
            "x_real": 0.5 + 0.001 * kind,
            "x_complex": 0.5 + 0.001 * kind,
        },
        "pairs": {"omega_i": np.ones(3)},
        "checkpoint": {"finished": True},
    }


def _synthetic_summary(tmp_path):
    """N = 16: 4 of 6 runs censored; N = 32: 1 of 6; N = 64: none."""
    rng, gamma_max = np.random.default_rng(9), 4e-3
    groups = []
    for n, censored in ((64, 0), (16, 4), (32, 1)):
        onsets = np.sort(rng.uniform(2e-4, 3.5e-3, 6 - censored))
        runs = [_fake_run(n, k, g, gamma_max) for k, g in enumerate([*onsets, *[None] * censored])]
        scene, proto = runs[0]["scene"], runs[0]["protocol"]
        g = Group(group_hash({**scene, "seed": 0}, proto), scene, proto, seeds=list(range(6)), runs=runs)
        groups.append(compute(g))
    groups = in_parameter_order(groups)
    fits = scaling(groups)
    write(tmp_path, groups, fits)
    labels = {g.name: g.label(varying(groups)) for g in groups}
    return write_report(tmp_path, groups, fits, labels).read_text()


def _floats(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]\d+)?", text)]


def test_report_claims_agree_with_summary_h5(tmp_path):
    report = _synthetic_summary(tmp_path)
    with h5py.File(tmp_path / "summary.h5", "r") as f:
        groups = list(f["groups"].values())
        assert [int(g["scene"].attrs["n"]) for g in groups] == [16, 32, 64]  # file order: parameters
        runs = sum(int(g.attrs["runs"]) for g in groups)
        censored = sum(int(g.attrs["runs"] - g.attrs["runs_with_birth"]) for g in groups)
        assert f"{runs} finished runs in {len(groups)} groups" in report
        assert f"{censored} of them had no birth" in report
        rows = [line for line in report.splitlines() if line.startswith("| n=")]
        assert [r.split("|")[1].strip() for r in rows] == ["n=16", "n=32", "n=64"]
        for row, g in zip(rows, groups):
            a = g.attrs
            cells = [c.strip() for c in row.split("|")[1:-1]]
            assert cells[3].startswith(f"{a['runs'] - a['runs_with_birth']}/{a['runs']}")
            assert a["censored_fraction"] == pytest.approx((a["runs"] - a["runs_with_birth"]) / a["runs"])
            median = a["gamma_c1_survival_median"]
            if np.isnan(median):
                assert cells[4].startswith("–")
            else:
                shown = _floats(cells[4])
                err = a["gamma_c1_survival_median_err"]
                assert shown[0] == pytest.approx(median, abs=0.06 * err) and shown[1] == pytest.approx(err, rel=0.05)
                assert shown[2] == pytest.approx(a["gamma_c1_survival_median_lo"], abs=0.06 * err)
        warned = [g for g in groups if np.isnan(g.attrs["gamma_c1_survival_median"])]
        assert len(warned) == 1 and "## Warnings" in report
        assert f"{warned[0].name.rsplit('/', 1)[1]}" in report.split("## Warnings")[1]
        (fit,) = f["scaling"].values()
        assert list(fit["n"][()]) == [32, 64] and len(fit.attrs["left_out"]) == 1
        table = report.split("## Finite-size scaling")[1]
        b, err = fit.attrs["exponent"], fit.attrs["exponent_err"]
        assert with_error(b, err) in table and number(fit["n"][0]) in table
