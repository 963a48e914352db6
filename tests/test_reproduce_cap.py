"""Fig. 12's cause of the abrupt law's complex pairs (reproduce.stages.abrupt
and figures.abrupt_cause): on a packing under the harmonic model with the
abrupt law, no pair while every contact is below the cap and tau = 0 (the
paper's statement); one contact put at the cap gives pairs, an antisymmetric
part of K of exactly 2 mu kn, and none once it is moved to the elastic side
with the turning taken away; the report's sentences are the ones the
measured rows make true."""

import dataclasses

import numpy as np
import pytest

from granstab import Model
from granstab.packing import Packing
from granstab.prepare import random_packing
from granstab.reproduce.figures.abrupt_cause import cause_differences, cause_lines, cause_numbers
from granstab.reproduce.stages.abrupt import (
    NOT_COUNTED,
    antisymmetric_norm,
    cap_cause,
    cap_cause_at,
    elastic_side,
)
from granstab.spectrum import dense_spectrum

MU = 3.0


@pytest.fixture(scope="module")
def below_and_at_cap():
    """A relaxed N = 16 packing (tau = 0), and the same with its most loaded contact at the cap, flagged sliding."""
    model = Model.scene("harmonic-abrupt", mu=MU)
    p = random_packing(16, phi=0.86, seed=0, model=model)
    p.relax("fire", tol=1e-13)
    t = p.contact_table()
    k = int(np.argmax(t.fn))
    i, j, tau = p.contacts
    tau = tau.copy()
    tau[k] = t.tstar[k]
    flagged = np.zeros(i.size, bool)
    flagged[k] = True
    q = Packing(
        p.positions,
        p.radii,
        p.box_side,
        p.gamma,
        model=model,
        angles=p.angles,
        contacts=(i, j, tau),
        contact_sliding=flagged,
    )
    return p, q


def test_below_the_cap_the_abrupt_law_is_symmetric_and_has_no_pair(below_and_at_cap):
    p, _ = below_and_at_cap
    k = p.stiffness_matrix()
    assert antisymmetric_norm(k) <= 1e-12 * abs(k).max()
    assert dense_spectrum(p).pairs.size == 0
    row = cap_cause_at(p, 0, max_force=None)
    assert row[0] == 0 and row[1:4] == (NOT_COUNTED,) * 3 and row[4] <= 1e-12


def test_a_contact_at_the_cap_gives_pairs_and_an_antisymmetric_part_of_2_mu_kn(below_and_at_cap):
    _, q = below_and_at_cap
    pairs = dense_spectrum(q, max_force=0.0).pairs.size
    assert pairs > 0
    sliding, elastic, paper, neither, asym_sliding, asym_turning, predicted = cap_cause_at(q, pairs, max_force=0.0)
    assert sliding == 1
    assert predicted == pytest.approx(2 * MU * q.model.kn, rel=1e-15)
    assert asym_sliding == pytest.approx(predicted, rel=1e-8)
    assert 0 < asym_turning < asym_sliding
    # without the turning the contact at the cap still gives pairs; with neither term K is symmetric
    assert paper > 0 and neither == 0
    r = elastic_side(q)
    assert not r.contact_sliding.any()
    assert antisymmetric_norm(r.stiffness_matrix(linearization="paper")) <= 1e-12 * abs(r.stiffness_matrix()).max()


def test_the_sentences_of_the_cause_are_the_ones_its_rows_make_true(below_and_at_cap):
    p, q = below_and_at_cap
    pairs = dense_spectrum(q, max_force=0.0).pairs.size
    rows = [cap_cause_at(p, 0, max_force=None), cap_cause_at(q, pairs, max_force=0.0)]
    cause = dataclasses.asdict(cap_cause(rows))
    laws = {
        "harmonic_abrupt": {"counts": np.array([0, pairs]), "cause": cause},
        "harmonic_smooth": {"on_same": np.array([0, 0]), "cause": cause},
    }
    nums = {"abrupt_steps": 1, "same_steps": 0, **cause_numbers(laws)}
    assert nums["abrupt_unflagged"] == 0 and nums["abrupt_sliding_no_pairs"] == 0
    assert nums["abrupt_paper_steps"] == 1 and nums["abrupt_neither_steps"] == 0
    assert nums["abrupt_asym_error"] < 1e-8
    lines = cause_lines(nums)
    claims = [c for c in lines if not isinstance(c, str)]
    assert claims and all(c.holds() for c in claims)
    text = " ".join(map(str, lines))
    assert "each has a contact flagged sliding" in text and "turning is not their cause" in text
    assert "smooth law's states" not in text  # no pair there: no sentence
    diffs = cause_differences(nums)
    assert all(c.holds() for c in diffs)
    assert "at every strain with no contact at the cap" in str(diffs[1])
    # the elastic side left a pair or not: the sentence says which, and holds either way
    assert ("no pair is left" in text) == (nums["abrupt_elastic_steps"] == 0)
