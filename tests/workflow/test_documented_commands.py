"""Every `snakemake` command the docs show runs as written (issue 27): the commands are collected from
the Markdown (code blocks and code spans of README.md, docs/**/*.md and config/README.md), not copied
here, and each is run with ``--dry-run`` in a copy of the workflow; a refused config says its sentence
first."""

import os
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

from tests import snakemake_cli

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
#: The site's generated and built pages are left out: they are made from the pages and the code read here.
BUILT = {"_build", "generated", "_generated"}
DOCS = [
    ROOT / "README.md",
    *sorted(p for p in (ROOT / "docs").rglob("*.md") if not BUILT & set(p.relative_to(ROOT / "docs").parts)),
    ROOT / "config" / "README.md",
]
#: What the docs' placeholders stand for in the copy: a study file the docs write out, a cluster's names.
PLACEHOLDERS = {"<study>": "my_study.yaml", "<account>": "an_account", "<partition>": "a_partition"}
FENCE = re.compile(r"^[ \t]*```[^\n]*\n(.*?)^[ \t]*```", re.M | re.S)  # a fence may be indented (a list item)


def code_texts(text: str) -> list[str]:
    """The lines of the code blocks and the code spans (a span may break across lines) of Markdown ``text``."""
    lines = [line.strip() for block in FENCE.findall(text) for line in block.splitlines()]
    spans = re.findall(r"`([^`]+)`", FENCE.sub("", text))
    return lines + [" ".join(span.split()) for span in spans]


def documented_commands() -> list[str]:
    """Every distinct ``snakemake ...`` command of the docs (each part of an ``a && b`` chain its own)."""
    found = []
    for path in DOCS:
        for code in code_texts(path.read_text()):
            for part in code.split("&&"):
                part = part.strip()
                if re.match(r"snakemake(\s|$)", part) and part not in found:
                    found.append(part)
    return found


def documented_study_files() -> dict[str, str]:
    """The study files the docs write out in full: a YAML block whose first line names the file (``# my_study.yaml: ...``)."""
    files = {}
    for path in DOCS:
        for block in FENCE.findall(path.read_text()):
            m = re.match(r"\s*# ([\w.-]+\.yaml)\b", block)
            if m:
                files[m.group(1)] = block
    return files


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A copy of the workflow (Snakefile, rules, config, profiles) with the docs' study files, no results."""
    where = tmp_path_factory.mktemp("docs")
    shutil.copy(ROOT / "Snakefile", where)
    for name in ("workflow", "config", "profiles"):
        shutil.copytree(ROOT / name, where / name)
    for name, text in documented_study_files().items():
        (where / name).write_text(text)
    return where


def snakemake(workdir: Path, args: list[str]) -> subprocess.CompletedProcess:
    return snakemake_cli.run(args, cwd=workdir, env={**os.environ, "PYTHONWARNINGS": ""}, timeout=300)


def test_the_docs_show_the_commands_this_test_runs():
    commands = documented_commands()
    assert "snakemake -c2" in commands and any("--config" in c for c in commands), commands
    assert all("..." not in c for c in commands), "a documented command elides part of itself"
    assert "my_study.yaml" in documented_study_files()


@pytest.mark.slow
@pytest.mark.parametrize("command", documented_commands())
def test_a_documented_command_runs_as_written(workdir, command):
    if "--report" in command:
        pytest.skip("a report needs a finished run: test_workflow.py::test_report_embeds_every_figure runs one")
    for placeholder, value in PLACEHOLDERS.items():
        command = command.replace(placeholder, value)
    proc = snakemake(workdir, [*shlex.split(command)[1:], "--dry-run"])
    assert proc.returncode == 0, f"{command}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    assert not (workdir / "results").exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    ("config", "sentence"),
    [
        (["study=x", "seeed=3"], "config: unknown config key 'seeed'; did you mean seed?"),
        (["study=x", "rtol=abc"], "config: rtol = 'abc' is text, not a number"),
        (["study=x", "sobol={target: {halfwidth: 2}}"], "config: sobol.target.halfwidth = 2 is outside the allowed"),
    ],
)
def test_a_refused_config_says_its_sentence_first(workdir, config, sentence):
    """Issue 27: every refusal began with 'WorkflowError in file .../common.smk, line 27:' and a Python
    frame; the sentence now comes first (after Snakemake's one line naming the profile)."""
    proc = snakemake(workdir, ["--dry-run", "--config", *config])
    assert proc.returncode != 0
    assert sentence in "\n".join(proc.stderr.splitlines()[:2]), proc.stderr
    assert "WorkflowError" not in proc.stderr and "Traceback" not in proc.stderr and 'File "' not in proc.stderr
