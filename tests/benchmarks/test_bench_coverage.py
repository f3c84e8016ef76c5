"""The coverage benchmark (benchmarks/coverage.py) on a few seeds: a row per correction, and the rule it
compares: with the correction, which only adds a condition for stopping, a seed's run stops no earlier
than without it."""

from benchmarks import coverage
from granular import study as st


def test_each_problem_prints_a_row_per_correction_and_the_correction_never_stops_earlier(monkeypatch, capsys):
    seeds = (2, 3, 5)  # seed 5 stops later with the correction
    names, f, _, _ = coverage.problem("ishigami")
    N = {
        correction: [st.sequential_indices(f, names, 64, coverage.target(correction), seed=s).N for s in seeds]
        for correction in (False, True)
    }
    assert all(a <= b for a, b in zip(N[False], N[True], strict=True)) and N[False] != N[True], N
    monkeypatch.setattr(coverage, "SEEDS", seeds)
    coverage.main(["--problems", "ishigami"])
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.startswith("ishigami")]
    assert [row[1] for row in rows] == ["False", "True"]
    assert [row[4] for row in rows] == [f"{sum(N[c]) / len(seeds):.0f}" for c in (False, True)]  # mean N reached
    assert all(0 <= float(row[2]) <= 1 for row in rows)  # a fraction of the intervals
