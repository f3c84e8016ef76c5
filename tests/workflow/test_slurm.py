"""The workflow on a real SLURM cluster: the documented command (docs/howto/slurm.md) through the shipped
profile workflow/profiles/slurm (Snakemake's cluster-generic executor with the profile's sbatch submit and
sacct status scripts), on small studies: the results equal a local run's, and a job that fails on the
cluster fails the run, names the job and keeps the outputs of the jobs before it; a job cancelled with
scancel while it runs, and one preempted, are retried and write the shards a local run writes; a run told
to stop (SIGINT, SIGTERM) stops. Skipped where no SLURM is reachable; .ci/slurm-up starts a one-node
cluster with accounting.

The account and partition come from GRANULAR_SLURM_ACCOUNT (default ``ci``, the account .ci/slurm-up
creates) and GRANULAR_SLURM_PARTITION (default: the cluster's default partition)."""

import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from tests import snakemake_cli

ROOT = Path(__file__).resolve().parents[2]
TINY = yaml.safe_load((ROOT / ".test" / "config" / "config.yaml").read_text())
# two of the default scenes (null drops the others): erosion and ease, a step and an uncertain slope
STUDY = {**TINY, "scenes": {"deposition": None, "steepen": None}}
NC_FILES = ("samples.nc", "ensemble.nc", "sobol.nc", "separation.nc")
# one scene whose two shards compute for seconds each on the cluster, time to cancel one: full fidelity at
# a tight tolerance (a shard ~3.7 s on a quiet machine, ~0.5 s at the default rtol). A shard logs its
# first progress line after its first chunk (16384 samples) and 1 s, half way through here.
SHARDED = {
    **TINY,
    "study": "cancel",
    "N": 8192,
    "fidelity": "full",
    "rtol": 1e-14,
    "progress_seconds": 0.5,
    "scenes": {"deposition": None, "ease": None, "steepen": None},
}
SHARD_FILES = ("design/000.nc", "design/001.nc", "shards/000.nc", "shards/001.nc")
SHARDS = [f"results/{SHARDED['study']}/erosion/{name}" for name in SHARD_FILES if name.startswith("shards/")]
URGENT = "ci-urgent"  # .ci/slurm-up's partition whose jobs preempt the default partition's


def _sinfo(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["sinfo", "-h", *args], capture_output=True, text=True, timeout=60)


def why_no_slurm() -> str | None:
    """Why no SLURM job can run from here, or None when a node is ready to take one."""
    if shutil.which("sinfo") is None:
        return "no SLURM here: sinfo is not on PATH (.ci/slurm-up starts a one-node cluster)"
    try:
        nodes = _sinfo("-t", "idle,mixed", "-o", "%n")
    except subprocess.TimeoutExpired:
        return "SLURM not reachable: sinfo did not answer within 60 s"
    if nodes.returncode != 0:
        return f"SLURM not reachable: sinfo failed: {nodes.stderr.strip()}"
    if not nodes.stdout.split():
        return f"SLURM reachable but no idle node: {_sinfo('-o', '%n %T').stdout.strip()}"
    return None


NO_SLURM = why_no_slurm()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(NO_SLURM is not None, reason=str(NO_SLURM))]


def partition() -> str:
    if "GRANULAR_SLURM_PARTITION" in os.environ:
        return os.environ["GRANULAR_SLURM_PARTITION"]
    default = [p for p in _sinfo("-o", "%P").stdout.split() if p.endswith("*")]
    return default[0].rstrip("*") if default else ""


def command(workdir: Path, *args, config=STUDY) -> tuple[list[str], dict]:
    """Snakemake's arguments on ``workdir``, and an environment with this checkout's code in every job
    (sbatch exports the environment)."""
    (workdir / "study.yaml").write_text(yaml.safe_dump(config))
    pythonpath = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    env = {**os.environ, "PYTHONWARNINGS": "", "PYTHONPATH": pythonpath}
    return ["-s", str(ROOT / "Snakefile"), "-d", str(workdir), *args, "--configfile", str(workdir / "study.yaml")], env


def snakemake(workdir: Path, *args, config=STUDY, check=True) -> subprocess.CompletedProcess:
    cmd, env = command(workdir, *args, config=config)
    proc = snakemake_cli.run(cmd, env=env, timeout=1200)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}")
    return proc


#: Seconds between Snakemake's status polls in these runs: the profile's 10 s suit a shared cluster, but
#: each job's end is seen up to one poll late, and a run here waits for four or five jobs in a row. Not
#: less: each poll starts status.py once per running job, CPU the jobs on this 2-core node need.
POLL_SECONDS = 3


def slurm_args(*targets) -> list[str]:
    """The documented command's arguments, polling every :data:`POLL_SECONDS`."""
    account = os.environ.get("GRANULAR_SLURM_ACCOUNT", "ci")
    return [
        *targets,
        "--workflow-profile",
        str(ROOT / "workflow" / "profiles" / "slurm"),
        "--default-resources",
        f"slurm_account={account}",
        f"slurm_partition={partition()}",
        "runtime=30",
        "mem_mb=2000",
        "--seconds-between-status-checks",
        str(POLL_SECONDS),
    ]


def on_slurm(workdir: Path, *targets, config=STUDY, check=True) -> subprocess.CompletedProcess:
    return snakemake(workdir, *slurm_args(*targets), config=config, check=check)


def start_on_slurm(workdir: Path, config, *targets) -> tuple[subprocess.Popen, Path]:
    """The documented command in the background, its output in a file, with SIGINT at its default as
    in a terminal: a test run started in the background (``cmd &``) ignores SIGINT, every child
    inherits that, and Python then keeps ignoring it (the SIGINT case would test nothing)."""
    args, env = command(workdir, *slurm_args(*targets), config=config)
    cmd, log = [*snakemake_cli.PROCESS, *args], workdir / "snakemake.out"
    with log.open("w") as out:
        return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env, preexec_fn=_sigint_default), log


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def rule_counts(proc) -> dict[str, str]:
    """Jobs per rule from the job table Snakemake prints (``-n --quiet rules``, or a run's "Job stats")."""
    out = proc.stdout + proc.stderr
    return dict(line.split() for line in out.splitlines() if len(line.split()) == 2 and line.split()[1].isdigit())


def slurm_job_ids(proc) -> list[str]:
    return re.findall(r"Submitted job \d+ with external jobid '(\d+)'", proc.stdout + proc.stderr)


def jobs_of(workdir: Path) -> dict[str, tuple[str, str]]:
    """{SLURM job id: (job name, state)} of the jobs the controller holds for ``workdir``."""
    out = subprocess.run(["squeue", "-h", "-o", "%i|%j|%T|%Z"], capture_output=True, text=True, timeout=60).stdout
    rows = [line.split("|") for line in out.splitlines() if line.count("|") == 3]
    return {job: (name, state) for job, name, state, where in rows if Path(where) == workdir}


def accounted_states(job_ids) -> dict[str, str]:
    """{SLURM job id: state} as sacct reports it."""
    out = subprocess.run(
        ["sacct", "-X", "-n", "-P", "-j", ",".join(job_ids), "-o", "JobIDRaw,State"],
        capture_output=True,
        text=True,
        timeout=60,
    ).stdout
    return dict(line.split("|", 1) for line in out.splitlines() if "|" in line)


def wait_for_a_running_shard(
    workdir: Path, proc: subprocess.Popen, timeout: float = 180.0, not_named: str = ""
) -> tuple[str, str]:
    """The SLURM job id and name of an evaluate_shard job of ``workdir`` once it is computing (its rule
    log has progress in it), not merely starting; with ``not_named`` (a job name), a job of another shard."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, f"snakemake ended ({proc.returncode}) before a shard ran"
        for job, (name, state) in jobs_of(workdir).items():
            if name.startswith("evaluate_shard.") and state == "RUNNING" and name != not_named:
                shard = name.rsplit(".", 1)[1]
                log = workdir / f"results/{SHARDED['study']}/erosion/logs/shard-{shard}.log"
                if log.exists() and log.stat().st_size > 0:
                    return job, name
        time.sleep(0.5)
    raise AssertionError(f"no evaluate_shard job ran within {timeout} s: {jobs_of(workdir)}")


def _status_poll_running(pid: int) -> bool:
    """Whether Snakemake (``pid``) has a status.py child running: a status poll in flight."""
    for task in Path(f"/proc/{pid}/task").glob("*"):
        for child in (task / "children").read_text().split():
            try:
                if "status.py" in Path(f"/proc/{child}/cmdline").read_text():
                    return True
            except OSError:  # the child ended
                continue
    return False


def during_a_status_poll(proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Return while one of Snakemake's status polls is in flight: the hard moment for a Ctrl-C. The
    executor interface then holds the polled jobs outside the list its cancel reads
    (snakemake-interface-executor-plugins ``RemoteExecutor._wait_for_jobs``), so Snakemake's own scancel
    misses them and the workflow's onerror hook (the profile's cancel.py) must cancel them."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if _status_poll_running(proc.pid):
            return
        time.sleep(0.01)
    raise AssertionError(f"no status poll seen within {timeout} s")


@pytest.fixture(scope="module")
def sharded_local_run(tmp_path_factory) -> Path:
    """The sharded study's shards run locally: what the cluster's shard jobs must write."""
    local = tmp_path_factory.mktemp("local")
    snakemake(local, "-c2", *SHARDS, config=SHARDED)
    return local


def test_a_study_on_slurm_equals_the_local_run_and_its_failing_job_fails_it(tmp_path, same_variables):
    """Each scene one SLURM job (shards: 1), then the verdict job, which fails on the cluster, twice (the
    profile's retries: 1): the claim fails in ease and ``separation.fail`` is true. The run exits non-zero
    naming that job and its log; every variable of every scene's file, kept, is as run here by
    granular.run_study (whose files are the local workflow's: tests/workflow/test_workflow.py), and the
    verdict job's log holds run_study's verdict lines. With ``fail`` false the same command would run the
    verdict job alone."""
    import granular

    config = {**STUDY, "shards": 1, "separation": {"fail": True}}
    cluster = tmp_path / "slurm"
    cluster.mkdir()
    proc = on_slurm(cluster, config=config, check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out[-3000:]
    # two scenes and two tries of the verdict, nothing run locally
    assert len(slurm_job_ids(proc)) == 4, out[-3000:]
    # each failed try: the status script's line (state, exit code, the job's output on the node), then
    # Snakemake's error block: the rule, then jobid, input, output, the rule's log, the SLURM job id
    ended = dict(re.findall(r"status\.py: SLURM job (\d+) ended FAILED, exit code 1:0; its output: (\S+)", out))
    errors = re.findall(
        r"Error in rule (\w+):\n(?:\s+(?!log:)\w+: .*\n)*\s+log: (\S+) .*\n\s+external_jobid: (\d+)", out
    )
    assert len(errors) == 2 and len(ended) == 2, out[-5000:]  # one job, two tries
    local = granular.run_study(config, tmp_path / "local", log=lambda line: None)  # it writes the verdict, always
    assert local.verdict[-1].startswith("separation claim FAILS in some scene (ease;"), local.verdict
    for rule, log, job in errors:
        assert rule == "verdict" and log == "results/tiny/logs/verdict.log"
        assert ended[job] == f"{cluster}/.snakemake/slurm_logs/verdict/{job}.log"
        assert "Error in rule verdict" in Path(ended[job]).read_text()  # the job's whole output on the node
    why = (cluster / "results/tiny/logs/verdict.log").read_text()  # the rule's log (of the last try)
    assert all(line in why for line in local.verdict) and "separation.fail is true" in why, why
    assert "At least one job did not complete successfully" in out
    assert not (cluster / "results/tiny/verdict.txt").exists()
    compared = 0
    for scene in ("erosion", "ease"):
        for name in NC_FILES:
            compared += same_variables(cluster / "results/tiny" / scene / name, tmp_path / "local" / scene / name)
        assert (cluster / "results/tiny" / scene / "figures/indices.png").stat().st_size > 10_000
    assert compared > 40
    # the cause removed, the same command would run the verdict alone: the scenes' files stand
    dry = snakemake(cluster, "-n", "--quiet", "rules", config={**config, "separation": {"fail": False}})
    assert rule_counts(dry) == {"verdict": "1", "all": "1", "total": "2"}, dry.stdout


def preempt(account: str) -> None:
    """A job in the urgent partition that needs every CPU of the node: SLURM preempts (cancels) the
    default partition's running jobs to start it."""
    cpus = _sinfo("-p", URGENT, "-o", "%c").stdout.split()[0]
    where = ["-p", URGENT, "-A", account, "-c", cpus, "--mem=500"]
    job = ["-J", "urgent", "--output=/dev/null", "--wrap", "sleep 2"]
    subprocess.run(["sbatch", *where, *job], check=True, capture_output=True, timeout=60)


def test_a_cancelled_and_a_preempted_job_are_retried_and_write_what_a_local_run_writes(
    tmp_path, sharded_local_run, same_variables
):
    """One shard job cancelled with scancel while it computes ("CANCELLED by 0" in sacct), then the other
    preempted by a job of a higher-priority partition ("PREEMPTED"), in one run: each fails; the
    profile's retries: 1 submits each again, and the shards' files (design rows and model runs) are those
    of a local run, from which the rest of the study follows (tests/workflow/test_workflow.py). Without
    the partition .ci/slurm-up makes to preempt from, only the scancel half runs."""
    urgent = bool(_sinfo("-p", URGENT, "-o", "%P").stdout.strip())
    cluster = tmp_path / "slurm"
    cluster.mkdir()
    proc, log = start_on_slurm(cluster, SHARDED, *SHARDS)
    try:
        cancelled, name = wait_for_a_running_shard(cluster, proc)
        faults = {cancelled: "CANCELLED by "}
        if urgent:  # both shards computing, then both faults at once: no retry can start in between
            preempted, _ = wait_for_a_running_shard(cluster, proc, not_named=name)
            faults[preempted] = "PREEMPTED"
        subprocess.run(["scancel", cancelled], check=True, timeout=60)
        if urgent:  # the urgent job needs the whole node: SLURM preempts the shard still running
            preempt(os.environ.get("GRANULAR_SLURM_ACCOUNT", "ci"))
        proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)  # a hang: Snakemake cancels its jobs
            proc.wait(timeout=120)
    out = log.read_text()
    assert proc.returncode == 0, out[-5000:]
    states = accounted_states(slurm_job_ids(subprocess.CompletedProcess([], 0, out, "")))
    assert all(states[job].startswith(state) for job, state in faults.items()), (faults, states)
    others = [state for job, state in states.items() if job not in faults]
    assert others == ["COMPLETED"] * len(SHARDS), states  # each shard's last try
    for job, state in faults.items():
        assert re.search(rf"status\.py: SLURM job {job} ended {state}", out), out[-5000:]
        # the error block names the SLURM job; Snakemake's retry may come after other jobs' lines
        block = re.search(
            rf"Error in rule evaluate_shard:\n\s+message: .*\n\s+jobid: (\d+)\n(?:\s+\w+: .*\n)*?\s+external_jobid: {job}\n",
            out,
        )
        assert block and f"Trying to restart job {block[1]}." in out, out[-5000:]
    compared = 0
    for name in SHARD_FILES:
        here, there = cluster / "results/cancel/erosion" / name, sharded_local_run / "results/cancel/erosion" / name
        compared += same_variables(here, there)
    assert compared > 20
    if not urgent:
        pytest.skip(f"the scancel half passed; no partition {URGENT} to preempt from (.ci/slurm-up makes one)")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_run_told_to_stop_stops(tmp_path, sig):
    """Told while a status poll is in flight. SIGINT (Ctrl-C): the run's jobs are cancelled (by Snakemake,
    and those it misses by the onerror hook), and it exits within a status poll (10 s). SIGTERM: no new
    job is submitted, and the run exits once its running jobs have ended."""
    # SIGINT must find the shard still computing when Snakemake cancels it: shards 4x as long
    proc, log = start_on_slurm(tmp_path, {**SHARDED, "N": 4 * SHARDED["N"]} if sig == signal.SIGINT else SHARDED)
    try:
        running, _ = wait_for_a_running_shard(tmp_path, proc)
        during_a_status_poll(proc)
        proc.send_signal(sig)
        t0 = time.monotonic()
        proc.wait(timeout=120)
        seconds = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    out = log.read_text()
    submitted = slurm_job_ids(subprocess.CompletedProcess([], 0, out, ""))
    assert running in submitted and proc.returncode != 0, out[-3000:]
    for _ in range(20):  # nothing queued or running (a cancelled job may stay COMPLETING a moment)
        left = {job: state for job, (_, state) in jobs_of(tmp_path).items() if state in ("PENDING", "RUNNING")}
        if not left:
            break
        time.sleep(0.5)
    assert not left, (left, out[-3000:])
    states = accounted_states(submitted)
    assert not (tmp_path / "results/cancel/erosion/samples.nc").exists()  # gather never ran
    if sig == signal.SIGINT:
        assert "Terminating processes on user request" in out, out[-3000:]
        # within a poll, under load
        assert seconds < 60 and states[running].startswith("CANCELLED"), (seconds, states, out[-3000:])
    else:
        assert "Will exit after finishing currently running jobs" in out, out[-3000:]
        assert states[running] == "COMPLETED" and len(submitted) == 2, states  # the shards ran to the end
