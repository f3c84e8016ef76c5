"""The Study object (issue 16): one canonical study however its file is written, names that protect
results, per-scene rerun triggers, and scenes whose only uncertain input is a slope."""

import copy
import dataclasses

import netCDF4
import numpy as np
import pytest
from conftest import default_config, merged, run_scene_steps, snakemake_merged

from granular import io, study
from granular.parameters import Parameters


def tiny(**changes) -> dict:
    cfg = merged(default_config(), {"N": 64, "shards": 1, "fidelity": "reduced", "sobol": {"replicates": 2}})
    return merged(cfg, changes)


def reordered(cfg: dict, which: int) -> dict:
    """``cfg`` with its parameters, scenes and every entry's keys listed in another order (0: as written)."""
    out = copy.deepcopy(cfg)

    def order(d: dict) -> dict:
        keys = list(d)
        keys = keys[::-1] if which == 1 else keys[1:] + keys[:1] if which == 2 else keys
        return {k: order(d[k]) if isinstance(d[k], dict) else d[k] for k in keys}

    return order(out)


def test_the_design_does_not_depend_on_the_order_of_the_parameters():
    """Item 1: a study file listing e first (as a merged, repeated default entry can) used to get e as the
    first design column, and so other numbers for the same study and seed."""
    base = tiny()
    e_first = copy.deepcopy(base)
    e_first["parameters"] = {"e": e_first["parameters"].pop("e"), **e_first["parameters"]}
    a, b = study.resolve_config(base), study.resolve_config(e_first)
    assert a == b
    assert a.design_names("erosion") == ("c_hat", "xi", "S", "Z", "e", "dummy")
    sa, sb = study.sample(a, "erosion"), study.sample(b, "erosion")
    for name in sa.data_vars:
        np.testing.assert_array_equal(sa[name].values, sb[name].values)


def test_the_default_studys_columns_keep_their_documented_order():
    """The canonical order starts with the default study's own order, so its documented numbers stay."""
    written = list(default_config()["parameters"])
    assert list(study.PARAMETER_ORDER[: len(written)]) == written
    assert sorted(study.PARAMETER_ORDER) == sorted(Parameters.names())


@pytest.mark.parametrize("which", [1, 2])
def test_the_same_study_in_three_key_orders_writes_identical_files(tmp_path, which):
    """Parameters, scenes, every entry's keys and the options in another order: every variable and
    every attribute (but the time of writing) of every file is the same."""
    base = tiny(scenes={"ease": default_config()["scenes"]["ease"], "erosion": default_config()["scenes"]["erosion"]})
    other = reordered(base, which)
    assert list(other["parameters"]) != list(base["parameters"])
    for scene in ("ease", "erosion"):
        files_a = run_scene_steps(base, scene, tmp_path / "a" / scene)
        files_b = run_scene_steps(other, scene, tmp_path / f"b{which}" / scene)
        for pa, pb in zip(files_a, files_b, strict=True):
            with netCDF4.Dataset(pa) as x, netCDF4.Dataset(pb) as y:
                ax = {k: x.getncattr(k) for k in x.ncattrs() if k not in ("created", "history")}
                ay = {k: y.getncattr(k) for k in y.ncattrs() if k not in ("created", "history")}
                assert ax.keys() == ay.keys()
                for k in ax:
                    assert np.array_equal(ax[k], ay[k]), (pa.name, k)
                assert list(x.variables) == list(y.variables)
                for name, var in x.variables.items():
                    u, v = var[...], y.variables[name][...]
                    assert np.array_equal(
                        np.ma.filled(u, np.nan), np.ma.filled(v, np.nan), equal_nan=u.dtype.kind == "f"
                    )
                    assert var.ncattrs() == y.variables[name].ncattrs(), (pa.name, name)


def test_a_study_file_without_a_name_is_named_after_the_file():
    """Item 2: a study file without ``study`` wrote into results/default/, replacing the default study's files."""
    assert study.unnamed_study_name({"N": 512, "wave_speed": "isentropic"}, ["studies/wide-e.yaml"]) == "wide-e"
    assert study.unnamed_study_name({"N": 512}, ["ease.narrow.yaml"]) == "ease.narrow"  # not 'ease' for two files
    assert study.unnamed_study_name({"study": "mine", "N": 512}, ["x.yaml"]) is None
    assert study.unnamed_study_name({}, []) is None  # the default study itself
    with pytest.raises(study.ConfigError, match="--config .* add study=NAME"):
        study.unnamed_study_name({"N": 512}, [])
    with pytest.raises(study.ConfigError, match="default study's: set study: NAME"):
        study.unnamed_study_name({"N": 512}, ["other/default.yaml"])


def test_the_memory_check_knows_sharded_jobs_hold_less():
    s = study.default_study().replace(N=2**21, second_order=True, wave_speed=["isothermal", "isentropic"])
    with pytest.raises(study.ConfigError, match=r"GB in its largest job.*raise shards"):
        study.check_memory(s, 25e9)
    study.check_memory(s.replace(shards=64), 25e9)  # 2^21 x 16 rows x 2 speeds at 270 B: 18 GB
    assert study.memory_estimate(s.replace(shards=64), "ease") < study.memory_estimate(s, "ease")


def test_an_erosion_scene_does_not_depend_on_the_wave_speed():
    """Item 6: changing wave_speed reran the erosion scenes, which have no flow wave."""
    a = study.resolve_config(default_config())
    b = a.replace(wave_speed="isentropic")
    for stage in ("sample", "evaluate", "analyse", "scene"):
        assert a.effective("erosion", stage) == b.effective("erosion", stage)
        assert a.effective("steepen", stage) == b.effective("steepen", stage)
    assert a.effective("deposition", "evaluate") != b.effective("deposition", "evaluate")
    assert a.effective("ease", "scene") != b.effective("ease", "scene")
    assert a.effective("deposition", "sample") == b.effective("deposition", "sample")
    assert a.scene("erosion").wave_speeds is None and b.scene("ease").wave_speeds == ("isentropic",)


def test_a_study_whose_only_uncertain_input_is_a_slope(tmp_path):
    """Item 9: at the paper's values, how much of the slope range breaks the claim; was refused with
    'the study needs at least one uncertain (non-constant) parameter'."""
    cfg = snakemake_merged(default_config(), {"N": 64, "fidelity": "reduced", "sobol": {"replicates": 2}})
    cfg["parameters"] = {}
    cfg["scenes"] = {"ease": default_config()["scenes"]["ease"]}
    s = study.resolve_config(cfg)
    assert s.inputs("ease") == ("phi1",) and s.design_names("ease") == ("phi1", "dummy")
    paths = run_scene_steps(cfg, "ease", tmp_path)
    sob = io.read_netcdf(paths[-2])
    st = sob["ST"].sel(output="t_d_over_t_flow").isel(wave_speed=0)
    assert float(st.sel(parameter="phi1")) > 0.9 and abs(float(st.sel(parameter="dummy"))) < 0.05
    sep = io.read_netcdf(paths[-1])
    assert 0.0 < float(sep["fraction_above_threshold"].isel(wave_speed=0)) < 1.0


def test_a_scene_with_nothing_uncertain_is_refused_naming_it():
    cfg = default_config()
    cfg["parameters"] = {}
    with pytest.raises(study.ConfigError, match=r"scenes\.erosion: nothing is uncertain"):  # the first in the file
        study.resolve_config(cfg)


def test_the_study_is_frozen_and_checked_again_on_replace():
    s = study.resolve_config(default_config())
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.N = 2048
    with pytest.raises(TypeError):
        s.parameters["e"] = {"distribution": "constant", "value": 0.6}
    with pytest.raises(study.ConfigError, match="N = 1000 is not a power of two"):
        s.replace(N=1000)
    assert s.replace(sobol={"replicates": 8}).sobol.R == 8 and s.sobol.R == 4


def test_the_default_study_ships_inside_the_package():
    """default_study() reads the package's copy (importlib.resources), which equals config/config.yaml."""
    from conftest import DEFAULT_CONFIG

    assert study.config.default_study_text() == DEFAULT_CONFIG.read_text()
    assert study.default_study() == study.resolve_config(default_config())
