"""What an import costs: the workflow's parse (every Snakemake command and every cluster job reads
workflow/rules/common.smk) and the model's relations import neither xarray nor numba, whose imports
take most of a second; a script that only reads files does not compile or load the kernels. Each case
runs in a fresh interpreter, and each would fail were one eager import put back."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("xarray", "numba", "pandas", "matplotlib")


def common_smk_imports() -> list[str]:
    """The granular import statements at the top of workflow/rules/common.smk, as written there."""
    source = (ROOT / "workflow" / "rules" / "common.smk").read_text()
    head = source[: source.index("\ntry:")]  # the imports precede the config's checks
    return [
        ast.unparse(node)
        for node in ast.parse(head).body
        if isinstance(node, ast.ImportFrom) and node.module.startswith("granular")
    ]


def loaded_after(code: str) -> set[str]:
    """Which of :data:`HEAVY` a fresh interpreter has imported after running ``code``."""
    probe = f"{code}\nimport sys\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return set(proc.stdout.split())


def test_the_workflows_parse_imports_no_dataset_or_kernel_library():
    """common.smk's imports, what its rules call at parse time on the default study, and the onstart
    hook's question whether a kernel cache is missing."""
    imports = common_smk_imports()
    assert any("resolve_config" in line for line in imports), imports
    code = "\n".join(
        [
            *imports,
            "import granular.study as st",
            "s = st.default_study()",
            "[st.job_memory(s, scene, job) for scene in s.scenes for job in ('scene', 'shard', 'analyse')]",
            "check_memory(s, 10**12); figure_names(s); partials_reduce(s); shard_slice(s, 0, 'erosion')",
            "from granular import kernels",
            "kernels.missing()",  # the Snakefile's onstart, before it imports precompile
        ]
    )
    assert loaded_after(code) == set()


def test_the_models_relations_and_scenes_import_without_xarray_or_numba():
    code = "import granular\ngranular.closures.collisional_coefficient(0.9)\ngranular.Scene.step(28.0, 29.0)"
    assert loaded_after(code) == set()


@pytest.mark.parametrize(
    ("code", "loaded"),
    [
        ("from granular import io, study\nfrom granular.pipeline import steps", {"xarray", "pandas"}),
        ("import granular\ngranular.timescales", {"xarray", "pandas", "numba"}),
    ],
)
def test_what_a_script_imports(code, loaded):
    """A rule's script reading and writing files loads xarray but not numba; the model loads both."""
    assert loaded_after(code) == loaded


@pytest.mark.parametrize("package", ["granular", "granular.study"])
def test_no_public_name_is_also_a_submodule(package):
    """A name imported on first use must not share its name with a submodule: once something imports the
    submodule, Python sets the package's attribute to it, and the name would then be the module
    (``granular.closures``, the module itself, excepted)."""
    import importlib
    import pkgutil

    module = importlib.import_module(package)
    submodules = {m.name for m in pkgutil.iter_modules(module.__path__)}
    assert set(module.__all__) & submodules <= {"closures"}
