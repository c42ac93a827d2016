"""Mutation fuzzing of the built-in scenario files through the validate path (see
tests/scenario_fuzz.py; ``make fuzz`` runs a larger campaign)."""

from __future__ import annotations

import time

from scenario_fuzz import AWKWARD, TICKS, campaign, mutant, report, seeds

MUTANTS = 10_000


def test_mutants_are_reproducible_and_varied() -> None:
    bases = seeds()
    assert mutant(0, 7, bases) == mutant(0, 7, bases)
    texts = {mutant(0, k, bases)[1] for k in range(200)}
    assert len(texts) > 190
    assert len({name for name, _ in (mutant(0, k, bases) for k in range(200))}) == len(bases)
    assert "4" * 4301 in AWKWARD


def test_ten_thousand_mutants_are_accepted_or_refused_on_one_line() -> None:
    start = time.perf_counter()
    tally = campaign(MUTANTS, seed=0, jobs=2)
    print("\n" + report(tally, time.perf_counter() - start))
    assert tally.mutants == MUTANTS
    assert tally.failures == []
    assert tally.accepted + tally.rejected == MUTANTS
    # both paths are exercised: many refusals, and accepted files simulated TICKS ticks
    assert tally.rejected > MUTANTS // 2
    assert tally.accepted > MUTANTS // 20
    assert tally.simulated > MUTANTS // 200
    assert TICKS >= 3
