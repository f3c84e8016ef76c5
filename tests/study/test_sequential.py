"""Accuracy on demand (``sobol.target``): the doubling reuses every model run, stops where it says, and
its final intervals cover the truth as often as they claim, with the correction for optional stopping
(Ishigami, Sobol' G and the default box against references computed here: benchmarks/coverage.py)."""

import numpy as np
import pytest

import granular
from benchmarks import coverage
from benchmarks.coverage import ishigami, names_of
from granular import io
from granular import study as st
from granular.study.sequential import block_rows, judged_halfwidths, new_blocks, old_blocks
from granular.study.targets import check_target


def test_the_smaller_design_is_part_of_the_larger():
    """Replicate r's rows at N / 4 are its first rows at N: old_blocks finds them, new_blocks the rest."""
    names, R = names_of(3), 4
    step = len(names) + 2
    small, large = (st.unit_design(names, N, seed=7, replicates=R) for N in (64, 256))
    np.testing.assert_array_equal(large[block_rows(old_blocks(64, 256, R), step)], small)
    both = np.sort(np.r_[old_blocks(64, 256, R), new_blocks(64, 256, R)])
    np.testing.assert_array_equal(both, np.arange(256))


def test_no_model_run_is_repeated_and_the_result_is_the_fixed_N_one():
    seen = []

    def counted(U):
        seen.append(U.copy())
        return ishigami(U)

    names = names_of(3)
    target = st.Target(halfwidth=0.02, N_max=2**14)
    run = st.sequential_indices(counted, names, 128, target, seed=11)
    rows = np.concatenate(seen)
    step = len(names) + 2
    assert len(np.unique(rows, axis=0)) == len(rows) == run.N * step == run.runs
    assert [lk.N for lk in run.looks] == [128 * 2**k for k in range(len(run.looks))]
    # the indices at the N reached are those of the fixed-N design at that N, bit for bit
    U = st.unit_design(names, run.N, seed=11, replicates=4)
    fixed = st.indices_dataset(ishigami(U), names, run.N, interval="replicates", replicates=4)
    for k in ("S1", "ST", "S1_conf", "ST_conf"):
        np.testing.assert_array_equal(run.indices[k].values, fixed[k].values)
    assert run.stop_reason == "target" and run.looks[-1].met and not any(lk.met for lk in run.looks[:-1])
    assert run.looks[-1].halfwidth <= 0.02 < run.looks[0].halfwidth


def test_the_budget_stops_it_and_says_so():
    names = names_of(3)
    run = st.sequential_indices(ishigami, names, 64, st.Target(halfwidth=1e-4, N_max=512), seed=1)
    assert run.stop_reason == "N_max" and run.N == 512 and not run.looks[-1].met
    run = st.sequential_indices(ishigami, names, 64, st.Target(halfwidth=1e-4, wall_seconds=1e-9), seed=1)
    assert run.stop_reason == "wall" and run.N == 64


@pytest.mark.parametrize(
    "target, message",
    [
        ({"halfwidth": 0.0}, "sobol.target.halfwidth = 0.0 is outside the allowed range 0 < halfwidth < 1"),
        ({"halfwidth": 0.01, "N_max": 3000}, "sobol.target.N_max = 3000 must be a power of two >= N = 1024"),
        ({"halfwidth": 0.01, "N_max": 512}, "sobol.target.N_max = 512 must be a power of two >= N = 1024"),
        ({"halfwidth": 0.01, "indices": ["S1", "S2"]}, "needs second_order: true"),
        ({"halfwidth": 0.01, "indices": ["S3"]}, "sobol.target.indices = 'S3' is not one of"),
    ],
)
def test_the_config_and_the_api_refuse_alike(target, message):
    with pytest.raises(st.ConfigError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        st.default_study().replace(sobol={"target": target})
    fields = {**target}
    for k in ("indices", "outputs"):
        if k in fields:
            fields[k] = tuple(fields[k])
    with pytest.raises(st.ConfigError, match=message.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")):
        check_target(st.Target(**fields), 1024)


def test_a_bootstrap_target_and_an_output_not_analysed_are_refused():
    with pytest.raises(st.ConfigError, match="interval: replicates"):
        st.default_study().replace(sobol={"interval": "bootstrap", "target": {"halfwidth": 0.01}})
    with pytest.raises(st.ConfigError, match="'t_bed' is not an analysed output"):
        st.default_study().replace(sobol={"target": {"halfwidth": 0.01, "outputs": ["t_bed"]}})


def test_a_scene_to_its_target_holds_the_numbers_of_the_fixed_N_run():
    """Adaptive fidelity included: its audit, drawn per N, is redone where the larger design changes it."""
    study = st.default_study().replace(N=256, sobol={"target": {"halfwidth": 0.05}})
    run = st.sequential_scene(study, "erosion", log=lambda line: None)
    assert run.record.stop_reason == "target" and run.study.N > 256
    fixed = st.default_study().replace(N=run.study.N)
    samples = st.sample(fixed, "erosion")
    ens = st.evaluate(fixed, "erosion", samples)
    for name in [*samples.data_vars, *ens.data_vars]:
        mine = (run.samples if name in samples else run.ensemble)[name].values
        np.testing.assert_array_equal(mine, (samples if name in samples else ens)[name].values, err_msg=name)
    sob = st.sobol_indices(fixed, "erosion", ens[st.sobol_variables(fixed, "erosion")])
    for name in ("S1", "ST", "S1_conf", "ST_conf"):
        np.testing.assert_array_equal(run.sobol[name].values, sob[name].values)
    step = fixed.block_size("erosion")
    # the runs: the design at the N reached once, and the blocks whose audit flag changed again
    assert run.study.N * step <= run.record.looks[-1].runs <= 1.05 * run.study.N * step


def test_the_files_record_the_looks_and_the_verdict_the_accuracy(tmp_path):
    config = {
        "study": "target",
        "N": 64,
        "fidelity": "reduced",
        "scenes": {"ease": None, "steepen": None},
        "sobol": {"target": {"halfwidth": 0.05}},
    }
    granular.run_study(config, out=tmp_path, log=lambda line: None)
    for scene in ("erosion", "deposition"):
        sobol = io.read_netcdf(tmp_path / scene / "sobol.nc")
        N = int(sobol.attrs["N_reached"])
        assert sobol.attrs["stop_reason"] == "target" and sobol.attrs["N_start"] == 64
        assert list(sobol["look_N"].values) == [64 * 2**k for k in range(sobol.sizes["look"])]
        assert sobol["look_N"].values[-1] == N == io.read_netcdf(tmp_path / scene / "samples.nc").attrs["N"]
        assert sobol["look_met"].values[-1] and sobol["look_halfwidth"].values[-1] <= 0.05
        assert sobol["look_seconds"].attrs["units"] == "s"
    verdict = (tmp_path / "verdict.txt").read_text()
    assert verdict.count("accuracy: N = ") == 2 and "(target reached)" in verdict


# ---- coverage: do the final intervals cover the truth as often as they say? ----


@pytest.mark.statistical
@pytest.mark.parametrize("name", ["ishigami", "sobol_g", "default_box"])
def test_the_final_intervals_cover_the_truth(name, capsys):
    """With the correction (the default), over benchmarks.coverage's 40 seeds. ``python -m
    benchmarks.coverage`` prints these beside the uncorrected runs (docs/howto/accuracy_on_demand.md)."""
    names, f, truth, refs = coverage.problem(name)
    if refs is not None:  # the reference's own error is far below the intervals being tested
        assert max(np.abs(refs[0][k] - refs[1][k]).max() for k in ("S1", "ST")) < 0.002
    cov, ratio, N = coverage.coverage(f, names, truth, coverage.target(correction=True))
    with capsys.disabled():
        print(
            f"\n{name}: target 0.02, correction True: coverage {cov:.3f}, median half-width / (1.96 RMS error) {ratio:.2f}, mean N reached {N:.0f}"
        )
    assert 0.90 <= cov <= 0.99
    assert 0.5 <= ratio <= 2.5  # an interval is a claim: not several times wider than the error it bounds


def test_the_memory_check_looks_at_the_largest_N_the_target_may_reach():
    study = st.default_study().replace(sobol={"target": {"halfwidth": 0.01, "N_max": 2**24}})
    need = st.memory_estimate(study, "deposition")
    assert need == st.memory_estimate(st.default_study().replace(N=2**24), "deposition")
    with pytest.raises(st.ConfigError, match="sobol.target.N_max = 16777216: scene deposition"):
        st.check_memory(study, need - 1)


def test_an_S2_target_is_judged_on_the_S2_intervals_too():
    """S2 is judged with the others; the correction compares it with the previous look's S2 (none at the
    first look, which therefore never stops a corrected run)."""
    names = names_of(3)
    target = st.Target(halfwidth=0.05, indices=("S1", "ST", "S2"), N_max=2**13)
    run = st.sequential_indices(ishigami, names, 64, target, seed=5, second_order=True)
    assert run.stop_reason == "target" and len(run.looks) >= 2
    U = st.unit_design(names, run.N, second_order=True, seed=5, replicates=4)
    fixed = st.indices_dataset(ishigami(U), names, run.N, second_order=True, interval="replicates", replicates=4)
    np.testing.assert_array_equal(run.indices["S2_conf"].values, fixed["S2_conf"].values)
    hw, judged = judged_halfwidths(run.indices, ("S2",), ["y"])
    assert judged.any() and hw[judged].max() <= 0.05
    # without S2 judged the same run stops no later
    fewer = st.sequential_indices(
        ishigami, names, 64, st.Target(halfwidth=0.05, N_max=2**13), seed=5, second_order=True
    )
    assert fewer.N <= run.N


def test_a_function_target_names_the_function_outputs():
    names = names_of(3)
    run = st.sequential_indices(ishigami, names, 64, st.Target(halfwidth=0.2, outputs=("y",)), seed=2)
    assert run.stop_reason == "target"
    with pytest.raises(st.ConfigError, match=r"\['z'\] not among the function's outputs \['y'\]"):
        st.sequential_indices(ishigami, names, 64, st.Target(halfwidth=0.2, outputs=("z",)), seed=2)


def test_the_audit_verdict_is_compared_whether_read_from_a_file_or_not():
    """join_ensemble gives up (None: every block runs again) exactly when the escalation flags differ,
    a list per wave speed in memory and an array once read back from netCDF."""
    study = st.default_study().replace(N=64, fidelity="reduced", wave_speed=["isothermal", "isentropic"])
    small, large = st.sample(study.replace(N=32), "deposition"), st.sample(study, "deposition")
    old = st.evaluate(study.replace(N=32), "deposition", small)
    todo = st.blocks_to_run(study, "deposition", large, small)
    part = st.evaluate(study, "deposition", large.isel(sample=block_rows(todo, study.block_size("deposition"))))
    for flags_old, flags_part, same in (
        ([0, 1], np.array([0, 1]), True),
        (np.array([0, 1]), np.array([1, 1]), False),
        (0, np.int64(0), True),
    ):
        old.attrs["escalated"], part.attrs["escalated"] = flags_old, flags_part
        joined = st.join_ensemble(study, "deposition", large, small, old, part)
        assert (joined is not None) == same
    full = st.evaluate(study, "deposition", large)
    for name in full.data_vars:
        np.testing.assert_array_equal(joined[name].values, full[name].values, err_msg=name)


def test_a_budget_that_ends_the_run_short_of_its_target_is_said_in_its_last_line(tmp_path):
    """Issue 27: with the budget spent before the target, the run's last line said only "separation
    claim holds in every scene"; the shortfall was inside one scene's verdict line."""
    config = {
        "study": "short",
        "N": 64,
        "fidelity": "closed_form",
        "scenes": {"deposition": None, "ease": None, "steepen": None},
        "sobol": {"target": {"halfwidth": 1e-4, "N_max": 128}},
    }
    lines = []
    result = granular.run_study(config, log=lines.append)
    assert lines[-1] == result.verdict[-1]
    assert result.verdict[-1].startswith("separation claim holds in every scene; sobol.target NOT reached in 1 of 1")
    assert "erosion stopped at N = 128 with half-width" in result.verdict[-1]
    assert "> 0.0001 (budget: the next doubling would exceed sobol.target.N_max)" in result.verdict[-1]
    reached = granular.run_study({**config, "sobol": {"target": {"halfwidth": 0.9}}}, log=lambda line: None)
    assert "NOT reached" not in reached.verdict[-1]
