"""The coverage benchmark (benchmarks/coverage.py) on two seeds: a row per correction, and the corrected
run's numbers are those of the function tests/study/test_sequential.py judges."""

from benchmarks import coverage


def test_each_problem_prints_a_row_per_correction(monkeypatch, capsys):
    monkeypatch.setattr(coverage, "SEEDS", range(1, 3))
    coverage.main(["--problems", "ishigami"])
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.startswith("ishigami")]
    assert [row[1] for row in rows] == ["False", "True"]
    names, f, truth, _ = coverage.problem("ishigami")
    cov, ratio, N = coverage.coverage(f, names, truth, coverage.target(correction=True))
    assert rows[1][2:] == [f"{cov:.3f}", f"{ratio:.2f}", f"{N:.0f}"]
