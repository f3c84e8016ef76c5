"""The Snakemake workflow end to end on a tiny study (N = 2^6): locally, through a real submit-based
executor (cluster-generic with a local submit command), and with configs that must fail early."""

import base64
import os
import re
import shutil
from pathlib import Path

import netCDF4
import pytest
import xarray as xr
import yaml

from tests import snakemake_cli

ROOT = Path(__file__).resolve().parents[2]
SNAKEFILE = ["-s", str(ROOT / "Snakefile")]
TINY = yaml.safe_load((ROOT / ".test" / "config" / "config.yaml").read_text())  # the tiny study of the catalog
TINY_SCENES = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["scenes"]
#: The tiny study's erosion and ease, the run most tests here share: a step that erodes and an uncertain
#: slope that deposits (the wave_speed and the slope an input). The two other default scenes run the same
#: rules, and a scene's numbers do not depend on the others (each scene is tested in tests/study).
STUDY = {**TINY, "scenes": {"deposition": None, "steepen": None}}
SCENES = ("ease", "erosion")

pytestmark = [pytest.mark.slow, pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")]


def run(workdir: Path, config: dict, *args, check=True):
    (workdir / "study.yaml").write_text(yaml.safe_dump(config))
    cmd = [*SNAKEFILE, "-d", str(workdir), *args, "--configfile", str(workdir / "study.yaml")]  # nargs="+": last
    proc = snakemake_cli.run(cmd, env={**os.environ, "PYTHONWARNINGS": ""}, timeout=300)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}")
    return proc


def rule_counts(proc) -> dict[str, str]:
    """Jobs per rule from the table of ``snakemake -n --quiet rules``."""
    out = proc.stdout + proc.stderr
    return {line.split()[0]: line.split()[1] for line in out.splitlines() if len(line.split()) == 2}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("tiny")
    proc = run(workdir, STUDY, "-c2")
    return workdir, proc


def test_tiny_study_writes_every_result(tiny):
    workdir, proc = tiny
    res = workdir / "results" / "tiny"
    for scene in SCENES:
        for name in ("samples.nc", "ensemble.nc", "sobol.nc", "separation.nc"):
            path = res / scene / name
            with xr.open_dataset(path) as ds:
                assert ds.attrs["study"] == "tiny" and ds.attrs["N"] == 64
                for var in ds.data_vars.values():
                    assert "units" in var.attrs and "long_name" in var.attrs, (name, var.name)
            with netCDF4.Dataset(path) as nc:
                assert "package_versions" in nc.ncattrs() and "config" in nc.ncattrs()
        for fig in TINY_FIGURES:
            assert (res / scene / "figures" / f"{fig}.png").stat().st_size > 10_000
        assert not list((res / scene).glob("**/*.tmp"))
    verdict = (res / "verdict.txt").read_text()
    # the slopes the default study spans: the claim fails towards a thin deposit (separation.fail is false)
    lines = dict(zip(SCENES, verdict.splitlines(), strict=False))  # by name
    assert "(deposition)" in lines["ease"] and "(erosion)" in lines["erosion"], verdict  # each its scene's
    assert "claim FAILS: fails where phi1 < 23." in lines["ease"] and "claim HOLDS" in lines["erosion"]
    assert "failure decided by phi1 (ST " in lines["ease"]
    assert "separation claim FAILS in some scene" in proc.stdout + proc.stderr


TINY_FIGURES = ("indices", "convergence", "ratio_distribution", "worst_ratio", "ratio_angle", "failure_region")
# a report item: its path, then (after its caption and job properties) the file as a base64 data URI
REPORT_IMAGE = re.compile(
    r'"(results/[^"]+\.png)": \{"name".*?"data_uri": "data:image/png;[^"]*?base64,([A-Za-z0-9+/=]+)"', re.S
)


def test_report_embeds_every_figure(tiny):
    """The self-contained report holds each figure of each scene once, as the very bytes of the file written."""
    workdir, _ = tiny
    run(workdir, STUDY, "--report", str(workdir / "report.html"))  # no --cores: every rule's threads are fixed
    html = (workdir / "report.html").read_text(errors="ignore")
    images = REPORT_IMAGE.findall(html)
    expected = {f"results/tiny/{s}/figures/{f}.png" for s in SCENES for f in TINY_FIGURES}
    assert sorted(path for path, _ in images) == sorted(expected)  # each once, no other
    assert html.count("data:image/png;") == len(expected)
    for path, data in images:
        assert base64.b64decode(data) == (workdir / path).read_bytes(), path


def test_sharded_path_through_a_submitting_executor(tiny, tmp_path, same_variables):
    """A shard job as a separately submitted process (cluster-generic + the local-cluster profile's submit
    script, each job its own Snakemake): the design rows and model runs of the tiny run's shard."""
    targets = [f"results/tiny/erosion/{kind}/000.nc" for kind in ("design", "shards")]
    submit = ROOT / "workflow" / "profiles" / "local-cluster" / "submit.sh"
    proc = run(
        tmp_path,
        STUDY,
        *targets,
        "--executor",
        "cluster-generic",
        "--cluster-generic-submit-cmd",
        str(submit),
        "-j",
        "1",
        "--seconds-between-status-checks",
        "1",
        "--latency-wait",
        "5",
    )
    assert "Submitted job" in proc.stdout + proc.stderr and "localrule" not in proc.stdout + proc.stderr
    assert sorted(p.name for p in (tmp_path / "results/tiny/erosion/shards").glob("*.nc")) == ["000.nc"]
    assert sum(same_variables(tmp_path / t, tiny[0] / t) for t in targets) > 10


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"colour": "blue"}, "unknown config key 'colour'"),
        ({"N": 2**30, "shards": 1}, "GB in its largest job"),  # too large for this machine: refused with what it needs
    ],
)
def test_wrong_config_fails_before_any_job(tmp_path, change, key):
    """The two refusals of the workflow's parse: the config's checks (every rule of them is tested on
    granular.study.resolve_config, tests/study/test_config.py) and the memory check against this machine."""
    proc = run(tmp_path, {**TINY, **change}, "-c1", check=False)
    assert proc.returncode != 0
    assert key in proc.stderr + proc.stdout
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize(
    ("shards", "rules", "absent"),
    [(2, ("evaluate_shard", "summarise_shard", "gather", "analyse", "verdict"), ("scene", "sample")),
     (1, ("scene", "verdict"), ("sample", "evaluate_shard", "summarise_shard", "gather", "analyse"))],
)  # fmt: skip
def test_dry_run_lists_the_study(tmp_path, shards, rules, absent):
    """Sharded, a scene is the shards (each builds its rows of the design), their partial results, gather
    and analyse; with one shard it is one job."""
    proc = run(tmp_path, {**TINY, "shards": shards}, "-n", "--quiet", "rules")
    assert proc.returncode == 0
    out = proc.stdout + proc.stderr
    counts = rule_counts(proc)
    for rule in rules:
        assert rule in counts, out
    for rule in absent:
        assert rule not in counts, out
    assert counts.get("scene" if shards == 1 else "analyse") == str(len(TINY_SCENES))


def test_a_study_file_without_a_name_writes_to_its_own_directory(tmp_path):
    """Issue 16, item 2: ``N: 512`` and ``wave_speed: isentropic`` alone reran the default scenes in
    results/default/; the study is now named after its file (study.yaml -> results/study/)."""
    proc = run(tmp_path, {"N": 512, "wave_speed": "isentropic"}, "-n", "--quiet", "rules")
    out = proc.stdout + proc.stderr
    assert "named 'study', after the file" in out
    proc = run(tmp_path, {"N": 512, "wave_speed": "isentropic"}, "-n", "--summary")
    assert "results/study/ease/sobol.nc" in proc.stdout and "results/default/" not in proc.stdout


def test_changing_the_wave_speed_reruns_only_the_deposition_scenes(tiny):
    """Issue 16, item 6: an erosion scene does not depend on wave_speed (Study.effective)."""
    workdir, _ = tiny
    proc = run(workdir, {**STUDY, "wave_speed": "isentropic"}, "-n", "--quiet", "rules")
    counts = rule_counts(proc)
    assert counts.get("evaluate_shard") == str(TINY["shards"]), proc.stdout + proc.stderr  # ease's, not erosion's
    assert counts.get("analyse") == "1" and "sample" not in counts
    run(workdir, STUDY, "-n")  # leave the study file as the other tests of the module expect it


def test_a_study_file_drops_merged_keys_with_null(tmp_path):
    """Snakemake merges a --configfile onto the default key by key; null drops a key the default's
    entry brings (a parameter made constant, a step made a start from rest)."""
    study_file = {
        **TINY,
        "shards": 1,
        "parameters": {"xi": {"distribution": "constant", "value": 0.0, "lower": None, "upper": None}},
        "scenes": {"ease": {"kind": "from_rest", "phi0": None, "phi1": 28.85}},
    }
    proc = run(tmp_path, study_file, "-n", "--quiet", "rules")
    assert rule_counts(proc).get("scene") == str(len(TINY_SCENES)), proc.stdout + proc.stderr


def test_failing_claim_fails_the_run_but_keeps_the_evidence(tiny, tmp_path):
    """Only the separation settings change: the evaluation is not rerun (the shards' partial results
    are); the verdict job fails. On a copy of the tiny run (times kept), which the other tests read as
    it was made."""
    workdir = tmp_path / "tiny"
    shutil.copytree(tiny[0], workdir, symlinks=True)
    shard = workdir / "results/tiny/erosion/shards/000.nc"
    summary = workdir / "results/tiny/erosion/separation_partials/000.nc"
    before, summarised = shard.stat().st_mtime_ns, summary.stat().st_mtime_ns
    # erosion alone: one analyse job reruns, not two (a scene's jobs do not depend on the others)
    one_scene = {**TINY, "scenes": {"deposition": None, "ease": None, "steepen": None}}
    cfg = {**one_scene, "separation": {"threshold": 1e-7, "fail": True}}
    proc = run(workdir, cfg, "-c2", check=False)
    assert proc.returncode != 0
    assert "claim FAILS" in proc.stdout + proc.stderr
    assert shard.stat().st_mtime_ns == before
    assert summary.stat().st_mtime_ns > summarised  # rerun: the threshold enters the shards' summaries
    with xr.open_dataset(workdir / "results/tiny/erosion/separation.nc") as ds:
        assert int(ds["claim_holds"]) == 0
    assert not (workdir / "results/tiny/verdict.txt").exists()


def test_slurm_profile_sets_resources_of_rules_that_exist(tmp_path):
    """A renamed rule would leave the SLURM profile's override silently unused."""
    profile = yaml.safe_load((ROOT / "workflow" / "profiles" / "slurm" / "config.yaml").read_text())
    named = set(profile["set-resources"]) | set(profile["set-threads"])
    rules = set()
    for shards in (1, 2):  # the study's rules depend on the sharding
        rules |= set(run(tmp_path, {**TINY, "shards": shards}, "--list-rules").stdout.split())
    assert {"scene", "analyse", "evaluate_shard"} <= rules
    assert named <= rules, f"the profile names rules the workflow lacks: {sorted(named - rules)}"


def test_one_shard_runs_each_scene_as_one_job_with_the_same_numbers(tiny, tmp_path, same_variables, close_variables):
    """The default shape (shards: 1, rule scene) through Snakemake: every file, no shards, and the
    same variables as the sharded run of the same study (the tiny run); sobol.nc and the failure indicator's indices
    to round-off, sharded coming from the shards' partial sums (granular.study.partials)."""
    run(tmp_path, {**STUDY, "shards": 1}, "-c2")
    assert TINY["shards"] == 2
    for scene in ("erosion", "ease"):
        one, two = tmp_path / "results/tiny" / scene, tiny[0] / "results/tiny" / scene
        assert (one / "benchmarks/scene.tsv").exists() and not (one / "shards").exists()
        assert (two / "shards").is_dir()
        assert (one / "figures/ratio_angle.png").stat().st_size > 10_000
        for name in ("samples.nc", "ensemble.nc"):
            same_variables(one / name, two / name)
        close_variables(one / "sobol.nc", two / "sobol.nc")
        # the failure indicator's indices, sharded, from the shards' sums too
        close_variables(one / "separation.nc", two / "separation.nc", close=lambda name: name.startswith("failure_"))


def test_keep_partials_keeps_the_results_and_the_partial_sums(tiny, tmp_path, same_variables):
    """``keep: partials``: a sharded run keeps its results and the shards' partial sums, and removes
    samples.nc, ensemble.nc and the shards' rows and runs once analyse has read them; its results are
    those of the tiny run, which keeps everything (one of its scenes, ease, where the claim fails: a
    scene's numbers do not depend on the others)."""
    lean_study = {**TINY, "scenes": {"erosion": None, "deposition": None, "steepen": None}, "keep": "partials"}
    run(tmp_path, lean_study, "-c2")
    lean, full = tmp_path / "results/tiny", tiny[0] / "results/tiny"
    *lines, summary = (lean / "verdict.txt").read_text().splitlines()
    assert len(lines) == 1 and set(lines) <= set((full / "verdict.txt").read_text().splitlines()), lines
    assert summary == "separation claim FAILS in some scene (ease; holds in 0 of 1)"
    for scene in ("ease",):
        here, there = lean / scene, full / scene
        assert not (here / "samples.nc").exists() and not (here / "ensemble.nc").exists()
        assert not list(here.glob("shards/*.nc")) and not list(here.glob("design/*.nc"))
        assert len(list(here.glob("partials/*.nc"))) == TINY["shards"]
        assert len(list(here.glob("separation_partials/*.nc"))) == TINY["shards"]
        assert not (here / "benchmarks/gather.tsv").exists()  # nothing read its files: no gather ran
        assert (here / "figures/worst_ratio.png").stat().st_size > 10_000
        for name in ("sobol.nc", "separation.nc"):
            same_variables(here / name, there / name)
    # granular.run_study keeps what the workflow keeps, and the same numbers
    import granular

    result = granular.run_study(lean_study, tmp_path / "python", log=lambda line: None)
    assert result["ease"].samples is None and result["ease"].ensemble is None
    assert "samples not kept" in repr(result)
    python = tmp_path / "python"
    assert sorted(p.relative_to(python) for p in python.glob("**/*.nc")) == sorted(
        p.relative_to(lean) for p in lean.glob("**/*.nc")
    )
    for name in ("sobol.nc", "separation.nc"):
        same_variables(python / "ease" / name, lean / "ease" / name)


def test_a_study_run_from_python_equals_the_workflow_run(tiny, tmp_path, same_variables):
    """granular.run_study on the study file Snakemake ran (the tiny run): the same files, variable by
    variable and attribute by attribute (apart from when and how each was made), and datasets equal to
    its files."""
    import granular
    from granular import io

    study_file = tmp_path / "study.yaml"
    study_file.write_text(yaml.safe_dump(STUDY))
    result = granular.run_study(study_file, tmp_path / "tiny", log=lambda line: None)
    assert result.study.name == "tiny" and set(result.scenes) == set(SCENES)
    snakemake_run = tiny[0] / "results" / "tiny"
    compared = 0
    for scene in result.scenes:
        for name in ("samples", "ensemble", "sobol", "separation"):
            ours, theirs = tmp_path / "tiny" / scene / f"{name}.nc", snakemake_run / scene / f"{name}.nc"
            compared += same_variables(ours, theirs)
            with netCDF4.Dataset(ours) as a, netCDF4.Dataset(theirs) as b:
                skip = {"created", "history"}
                assert {k: a.getncattr(k) for k in a.ncattrs() if k not in skip} == {
                    k: b.getncattr(k) for k in b.ncattrs() if k not in skip
                }, (scene, name)
            disk = io.read_netcdf(theirs)
            xr.testing.assert_identical(getattr(result[scene], name).drop_attrs(), disk.drop_attrs())
    assert compared > 50
    assert "\n".join(result.verdict) + "\n" == (snakemake_run / "verdict.txt").read_text()
    with pytest.raises(FileExistsError, match="overwrite=True"):
        granular.run_study(study_file, tmp_path / "tiny", log=lambda line: None)
