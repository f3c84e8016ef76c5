"""The default study's verdict as the README and docs/study.md quote it is what the default study prints.

The quoted lines are excerpts: ``(...)`` or ``...`` stands for what was cut, a line wrapped in the page
continues indented. Every other piece must be the real output, character for character, in order, so a
change of the design, the model or the verdict's wording that moves a quoted number fails here instead
of leaving the pages stale.
"""

from __future__ import annotations

import re

import pytest
from conftest import ROOT, default_config, run_scene_steps

from granular import steps, study

PAGES = ["README.md", "docs/study.md"]
CUT = re.compile(r"\(\.\.\.\)|\.\.\.")


def _code_blocks(text: str) -> list[list[str]]:
    """The lines of each fenced code block of a Markdown page."""
    blocks, current = [], None
    for row in text.splitlines():
        if row.startswith("```"):
            blocks, current = (blocks + [current], None) if current is not None else (blocks, [])
        elif current is not None:
            current.append(row)
    return blocks


def _quoted_verdicts(text: str) -> list[str]:
    """The verdict lines of the page's code blocks, wrapped lines joined."""
    lines = []
    for rows in _code_blocks(text):
        if not rows or not rows[0].startswith(("step ", "from rest ", "arrest ")):
            continue
        for row in rows:
            if row.startswith("  ") and lines:
                lines[-1] += " " + row.strip()
            else:
                lines.append(row.strip())
    return lines


@pytest.fixture(scope="module")
def default_verdict(tmp_path_factory) -> list[str]:
    """The lines of verdict.txt from the default config (figures left out: they do not enter it)."""
    cfg = default_config()
    out = tmp_path_factory.mktemp("default")
    paths = []
    for name in study.resolve_config(cfg)["scenes"]:
        (out / name).mkdir()
        paths.append(str(run_scene_steps(cfg, name, out / name)[-1]))
    steps.verdict(paths, str(out / "verdict.txt"), fail=False, log=lambda line: None)
    return (out / "verdict.txt").read_text().splitlines()


def test_the_cut_matcher_can_fail():
    real = "step 28 -> 29 deg (erosion): claim HOLDS: max t_e / t_flow = 0.000187 < threshold 0.01"
    assert _is_excerpt("step 28 -> 29 deg (erosion): claim HOLDS: max t_e / t_flow = 0.000187 ...", real)
    assert not _is_excerpt("step 28 -> 29 deg (erosion): claim HOLDS: max t_e / t_flow = 0.0002 ...", real)
    assert not _is_excerpt("... threshold 0.01 ... claim HOLDS", real)  # out of order


def _is_excerpt(quoted: str, real: str) -> bool:
    at = 0
    for piece in (p.strip() for p in CUT.split(quoted)):
        found = real.find(piece, at)
        if found < 0:
            return False
        at = found + len(piece)
    return True


@pytest.mark.parametrize("page", PAGES)
def test_the_quoted_verdict_is_the_default_run(page, default_verdict):
    quoted = _quoted_verdicts((ROOT / page).read_text())
    assert quoted, f"{page} quotes no verdict"
    for line in quoted:
        head = line.split(":")[0]
        real = [r for r in default_verdict if r.split(":")[0] == head]
        assert real, f"{page}: no scene of the default study prints {head!r}"
        assert _is_excerpt(line, real[0]), f"{page} quotes\n  {line}\nbut the default study prints\n  {real[0]}"
