"""What the README and the documentation pages quote of the default study is what the default study gives:
the verdict lines, the table of the largest total-order indices (each value the run's, rounded as printed),
the example study file, the files' global attributes, the S2 table and the run_study example.

The quoted lines are excerpts: ``(...)`` or ``...`` stands for what was cut, a line wrapped in the page
continues indented. Every other piece must be the real output, in order and character for character
(the full model's integrator error within 1 %), so a change of the design, the model or the verdict's
wording that moves a quoted number fails here instead of leaving the pages stale.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import ROOT, default_config, run_scene_steps, snakemake_merged

from granular import study
from granular.pipeline import steps

PAGES = ["README.md", "docs/study.md"]
#: The pages the other checks read (docs/study.md was split into the site's pages).
STUDY_PAGE = ROOT / "docs" / "study.md"
OWN_STUDY_PAGE = ROOT / "docs" / "howto" / "own_study.md"
FILES_PAGE = ROOT / "docs" / "reference" / "files.md"
SECOND_ORDER_PAGE = ROOT / "docs" / "howto" / "second_order.md"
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
def default_run(tmp_path_factory) -> Path:
    """The default config's scenes and verdict.txt in a directory (figures left out: nothing quoted
    comes from them)."""
    cfg = default_config()
    out = tmp_path_factory.mktemp("default")
    paths = []
    for name in study.resolve_config(cfg).scenes:
        (out / name).mkdir()
        paths.append(str(run_scene_steps(cfg, name, out / name)[-1]))
    steps.verdict(paths, str(out / "verdict.txt"), fail=False, log=lambda line: None)
    return out


@pytest.fixture(scope="module")
def default_verdict(default_run) -> list[str]:
    return (default_run / "verdict.txt").read_text().splitlines()


def test_the_cut_matcher_can_fail():
    real = "step 28 -> 29 deg (erosion): claim HOLDS: max t_e / t_flow = 0.000187 < threshold 0.01"
    assert _is_excerpt("step 28 -> 29 deg (erosion): claim HOLDS: max t_e / t_flow = 0.000187 ...", real)
    assert not _is_excerpt("step 28 -> 29 deg (erosion): claim HOLDS: max t_e / t_flow = 0.0002 ...", real)
    assert not _is_excerpt("... threshold 0.01 ... claim HOLDS", real)  # out of order
    assert not _is_excerpt("... max t_e / t_flow = 0.0001875 ...", real)
    audit = "full model on 88/8192 samples, max |t_flow full - reduced| = 4.64e-07 (relative 3.49e-09), t_bed"
    assert _is_excerpt("... max |t_flow full - reduced| = 4.66e-07 (relative 3.47e-09), t_bed", audit)
    assert not _is_excerpt("... max |t_flow full - reduced| = 4.54e-07 ...", audit)
    assert not _is_excerpt("full model on 88/8200 samples ...", audit)
    assert _number("3.6·10⁻⁴") == (pytest.approx(3.6e-4), pytest.approx(0.5e-5))
    assert _number("0.0074") == (0.0074, pytest.approx(0.00005))


NUMBER = re.compile(r"\d+(?:\.\d+)?(?:e[-+]?\d+)?")
#: The numbers that are the full model's integrator error, max |t_flow full - reduced| and its relative
#: size: their last digits may differ between processors, so they agree within 1 %. Every other
#: number (counts, angles, ratios, t_bed, made of closed forms or located events) must be the run's.
LOOSE_AFTER = re.compile(r"(?:reduced\| = |\(relative )$")
LOOSE = 0.01


def _is_excerpt(quoted: str, real: str) -> bool:
    """Each piece of ``quoted`` between cuts occurs in ``real``, in order: its words and numbers as the
    run prints them, but for the integrator's error (:data:`LOOSE_AFTER`), within :data:`LOOSE`."""
    at = 0
    for piece in (p.strip() for p in CUT.split(quoted)):
        texts = NUMBER.split(piece)
        match = re.compile(f"({NUMBER.pattern})".join(re.escape(t) for t in texts)).search(real, at)
        if match is None:
            return False
        for before, q, r in zip(texts, NUMBER.findall(piece), match.groups(), strict=False):
            loose = LOOSE_AFTER.search(before) is not None
            if (abs(float(q) - float(r)) > LOOSE * abs(float(r))) if loose else q != r:
                return False
        at = match.end()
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


# The table of the largest total-order indices in docs/study.md: "| scene | output | S 0.997 ± 0.04, ... |".
SYMBOLS = {"ĉ": "c_hat", "ξ": "xi", "S": "S", "Z": "Z", "e": "e", "φ0": "phi0", "φ1": "phi1"}
SUPERSCRIPT = str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789")
ENTRY = re.compile(r"^(\S+) ([0-9.]+(?:·10[⁻⁰-⁹]+)?)(?: ± ([0-9.]+))?$")


def _number(text: str) -> tuple[float, float]:
    """A number as printed and half a unit of its last digit: what rounding the real value may differ by."""
    mantissa, _, power = text.partition("·10")
    scale = 10.0 ** int(power.translate(SUPERSCRIPT)) if power else 1.0
    decimals = len(mantissa.partition(".")[2])
    return float(mantissa) * scale, 0.5 * 10.0**-decimals * scale * (1 + 1e-9)


def _index_table(text: str) -> list[tuple[str, list[str], str, str, str | None]]:
    """(scene, outputs, parameter, ST as printed, half-width as printed or None) per entry of the table."""
    rows, scene = [], None
    table = text.split("| scene | output | largest total-order indices")[1].split("\n\n")[0]
    for line in table.splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        scene = cells[0].split(" (")[0]
        outputs = [o.strip().replace(" / ", "_over_") for o in cells[1].split(",")]
        for entry in re.split(r"[,;]", re.sub(r"\([^)]*\)", "", cells[2])):
            match = ENTRY.match(entry.strip())
            assert match, f"docs/study.md index table: cannot read {entry.strip()!r} in {line!r}"
            rows.append((scene, outputs, SYMBOLS[match[1]], match[2], match[3]))
    return rows


def test_the_index_table_is_the_default_run(default_run):
    """Every ST and half-width of the table is the default run's, rounded as printed."""
    from granular import io

    rows = _index_table(STUDY_PAGE.read_text())
    assert len(rows) > 20
    wrong = []
    for scene, outputs, parameter, value, half_width in rows:
        with io.open_netcdf(default_run / scene / "sobol.nc") as ds:
            ds = ds.isel(wave_speed=0) if "wave_speed" in ds.dims else ds
            for output in outputs:
                pair = ds.sel(output=output, parameter=parameter)
                real = {"ST": float(pair["ST"]), "ST_conf": float(pair["ST_conf"])}
                for name, printed in (("ST", value), ("ST_conf", half_width)):
                    if printed is None:
                        continue
                    quoted, tolerance = _number(printed)
                    if abs(real[name] - quoted) > tolerance:
                        wrong.append(f"{scene} {output} {parameter}: {name} {printed} quoted, {real[name]:.3g} run")
    assert not wrong, "docs/study.md index table differs from the default run:\n" + "\n".join(wrong)


def _example_study_file() -> dict:
    """The study file docs/howto/own_study.md shows."""
    import yaml

    text = OWN_STUDY_PAGE.read_text()
    blocks = [b for b in _code_blocks(text) if b and b[0].startswith("# my_study.yaml")]
    assert len(blocks) == 1, "docs/howto/own_study.md: one my_study.yaml example expected"
    return yaml.safe_load("\n".join(blocks[0]))


def test_the_example_study_file_is_accepted():
    """Merged onto the default as Snakemake merges it, the page's example is a valid study."""
    import copy

    from snakemake.utils import validate

    merged = snakemake_merged(default_config(), _example_study_file())
    validate(copy.deepcopy(merged), str(ROOT / "workflow" / "schemas" / "config.schema.json"))
    cfg = study.resolve_config(merged)
    assert cfg.name == "steep"
    assert set(cfg.scenes) == {"deposition", "steepen", "steep", "start"}
    assert cfg.parameters["xi"] == {"distribution": "constant", "value": 0.0}
    assert "alpha" in cfg.uncertain_parameters


def _documented_global_attributes(text: str) -> tuple[set[str], set[str]]:
    """(every file's global attributes, the provenance attributes) as docs/reference/files.md lists them: the
    backticked names of the sentence "every file has the global attributes ..." and of the section
    "Global attributes of every file (provenance)"."""
    name = re.compile(r"`([A-Za-z_]+)`")
    every = text.split("every file has the global attributes", 1)[1].split("\n\n", 1)[0]
    provenance = text.split("### Global attributes of every file (provenance)", 1)[1].split("###", 1)[0]
    return set(name.findall(every.split(".\n", 1)[0])), set(name.findall(provenance))


def test_the_documented_global_attributes_are_the_files(default_run):
    """The attributes docs/reference/files.md says every file has are those every file has (wave_speed: deposition
    only); any other global attribute of a file is named on the page too."""
    text = FILES_PAGE.read_text()
    every, provenance = _documented_global_attributes(text)
    assert {"Conventions", "references", "seed", "config", "wave_speed"} <= every | provenance
    import netCDF4

    files = sorted(default_run.glob("*/*.nc"))
    assert len(files) >= 12
    common = None
    for path in files:
        with netCDF4.Dataset(path) as ds:
            present = set(ds.ncattrs())
            if ds.getncattr("regime") == "erosion":  # no flow wave in erosion: no wave_speed attribute
                assert "wave_speed" not in present, path
                present.add("wave_speed")
        common = present if common is None else common & present
        undocumented = sorted(a for a in present if f"`{a}`" not in text)
        assert not undocumented, (path.relative_to(default_run), undocumented)
    assert common == every | provenance, sorted(common ^ (every | provenance))


def _s2_table(text: str) -> list[tuple[int, str, str, str, str]]:
    """The rows of docs/howto/second_order.md's "What N second-order indices need" table: (N, S2 ± half-width, floor, flag)."""
    section = text.split("**What N second-order indices need.**", 1)[1].split("\n\n", 2)[1]
    rows = []
    for row in section.splitlines()[2:]:
        n, value, floor, flag = (c.strip() for c in row.strip("|").split("|"))
        rows.append((2 ** int(n.split()[0].split("^")[1]), value, floor, flag))
    return rows


def _within_print(value: float, printed: str) -> bool:
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return abs(value - float(printed)) <= 0.5 * 10.0**-decimals + 1e-12


def test_the_s2_table_is_the_run(tmp_path):
    """The cheap rows (N up to 2^11) of the S2 table, rerun: ĉ × S on t_e / t_flow, its half-width, the
    S2 noise floor and the flag, each as printed."""
    import xarray as xr

    rows = [r for r in _s2_table(SECOND_ORDER_PAGE.read_text()) if r[0] <= 2**11]
    assert len(rows) >= 2 and {r[3] for r in rows} == {"yes", "no"}
    for N, value, floor, flag in rows:
        cfg = default_config()
        cfg.update(N=N, second_order=True, fidelity="reduced")
        cfg["scenes"] = {"erosion": cfg["scenes"]["erosion"]}
        out = tmp_path / str(N)
        out.mkdir()
        with xr.open_dataset(run_scene_steps(cfg, "erosion", out)[-2]) as s:
            ratio = s.sel(output="t_e_over_t_flow", parameter="c_hat", parameter_2="S")
            s2, hw = float(ratio.S2), float(ratio.S2_conf)
            got_floor = float(s.noise_floor_S2.sel(output="t_e_over_t_flow"))
            flagged = bool(ratio.S2_above_noise)
        printed, printed_hw = (v.strip() for v in value.split("±"))
        assert _within_print(s2, printed) and _within_print(hw, printed_hw), (N, s2, hw, value)
        assert _within_print(got_floor, floor), (N, got_floor, floor)
        assert flagged == (flag == "yes"), (N, flagged, flag)


def test_the_python_example_runs(capsys):
    """docs/howto/own_study.md's run_study example, executed as written."""
    blocks = ["\n".join(b) for b in _code_blocks(OWN_STUDY_PAGE.read_text())]
    (example,) = [b for b in blocks if "granular.run_study(" in b and b.startswith("import granular")]
    namespace: dict = {}
    exec(compile(example, "docs/howto/own_study.md", "exec"), namespace)
    result = namespace["result"]
    assert set(result.scenes) == {"erosion", "deposition"} and len(result.verdict) == 3
    assert result.directory is None
    printed = capsys.readouterr().out
    assert "claim HOLDS" in printed and "c_hat" in printed
    assert namespace["st"].sizes == {"parameter": 6}


def test_the_readme_example_runs(capsys):
    """README.md's short example, executed as written (its printed numbers checked where it quotes them)."""
    import matplotlib

    matplotlib.use("Agg")
    blocks = ["\n".join(b) for b in _code_blocks((ROOT / "README.md").read_text())]
    (example,) = [b for b in blocks if "granular.Parameters()" in b and "run_study" in b]
    namespace: dict = {}
    exec(compile(example, "README.md", "exec"), namespace)
    t_e, t_flow = (float(v) for v in capsys.readouterr().out.splitlines()[0].split())
    assert round(t_e, 4) == 1.0e-3 and round(t_flow) == 67  # "~1.0e-3 and ~67 time units"
    assert namespace["result"].study.N == 256 and len(namespace["result"].verdict) == 5


def test_the_readme_quotes_the_compile_time_the_notice_gives():
    """README's "(about N s, once after an install)" is the notice's numbers (granular.kernels.COMPILE_SECONDS)
    for both families built one after the other, as on a busy 2-core machine."""
    from granular import kernels

    text = " ".join((ROOT / "README.md").read_text().split())
    quoted = re.search(r"on-disk cache \(about (\d+) s, once after an install\)", text)
    assert quoted, "README no longer quotes the compile time"
    assert int(quoted.group(1)) == sum(kernels.COMPILE_SECONDS.values())
