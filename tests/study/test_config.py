"""The study config: schema, defaults, and errors that name the key before anything runs."""

import copy
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import snakemake_merged
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from granular import closures, study

ROOT = Path(__file__).resolve().parents[2]


DEFAULT = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


@pytest.fixture
def default():
    return copy.deepcopy(DEFAULT)


def test_default_config_is_valid(config_schema, default):
    validate(copy.deepcopy(default), config_schema)
    cfg = study.resolve_config(default)
    assert cfg.name == "default"
    assert set(cfg.scenes) == {"erosion", "deposition", "ease", "steepen"}
    assert cfg.scene("ease").angles == cfg.scene("steepen").angles == ("phi1",)
    assert cfg.N & (cfg.N - 1) == 0
    assert cfg.uncertain_parameters == ("c_hat", "xi", "S", "Z", "e")


def test_default_box_lies_inside_the_dense_limit(default):
    """tan(29 deg) must stay below k(e) for every e of the box (Eq. 16); k is checked, not assumed."""
    e = np.linspace(default["parameters"]["e"]["lower"], default["parameters"]["e"]["upper"], 1001)
    assert closures.dense_limit_slope(e).min() > math.tan(math.radians(29.0))
    for name in default["scenes"]:
        assert study.validity_problems(study.resolve_config(default), name) == []


def test_resolve_is_idempotent(default):
    cfg = study.resolve_config(default)
    assert study.resolve_config(cfg) is cfg
    assert study.resolve_config(cfg.config()) == cfg


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda c: c.update(bogus=1), "unknown config key 'bogus'"),
        (lambda c: c["sobol"].update(bootstraps=9), "unknown config key sobol.'bootstraps'"),
        (lambda c: c.update(N=1000), "N = 1000 is not a power of two.*512 or 1024"),
        (lambda c: c["parameters"]["Z"].update(lower=7.0), "parameters.Z: lower = 7.0 must be below upper = 6.0"),
        (lambda c: c["parameters"]["S"].update(distribution="gamma"), "parameters.S.distribution = 'gamma'"),
        (lambda c: c["parameters"].update(zeta={"distribution": "uniform", "lower": 0, "upper": 1}), "parameters.zeta"),
        (lambda c: c["parameters"]["xi"].update(upper=1.5), r"parameters.xi.upper: .*0 <= xi <= 1"),
        (lambda c: c["parameters"]["S"].update(mean=3.0), "unknown key parameters.S.'mean'"),
        (lambda c: c["scenes"]["erosion"].update(phi1=95.0), "scenes.erosion"),
        (lambda c: c["scenes"]["erosion"].update(kind="avalanche"), "scenes.erosion.kind = 'avalanche'"),
        (lambda c: c.update(wave_speed="adiabatic"), "wave_speed = 'adiabatic'"),
        (lambda c: c["sobol"].update(confidence_level=1.5), "sobol.confidence_level = 1.5"),
        (lambda c: c.update(shards=0), "shards = 0"),
    ],
)
def test_wrong_config_names_the_key(default, change, message):
    change(default)
    with pytest.raises(study.ConfigError, match=message):
        study.resolve_config(default)


@pytest.mark.parametrize(
    "change",
    [
        lambda c: c.update(bogus=1),
        lambda c: c["parameters"]["S"].update(distribution="gamma"),
        lambda c: c["parameters"].update(zeta={"distribution": "uniform", "lower": 0, "upper": 1}),
        lambda c: c.update(N="many"),
        lambda c: c["separation"].update(threshold=-1),
    ],
)
def test_schema_rejects_the_same_mistakes(config_schema, default, change):
    change(default)
    with pytest.raises(WorkflowError):
        validate(default, config_schema)


def test_box_crossing_the_dense_limit_is_refused_naming_the_bound(default):
    default["parameters"]["e"]["upper"] = 0.7
    with pytest.raises(study.ConfigError) as err:
        study.resolve_config(default)
    text = str(err.value)
    assert "scenes.erosion" in text and "parameters.e.upper" in text
    assert "e < 0.639" in text  # where k(e) = tan(29 deg)
    assert "invalid_samples: drop" in text


def test_box_crossing_is_allowed_when_dropping(default):
    default["parameters"]["e"]["upper"] = 0.7
    default["invalid_samples"] = "drop"
    cfg = study.resolve_config(default)
    assert study.validity_problems(cfg, "erosion")


def test_alpha_box_without_initial_flow_is_refused(default):
    default["parameters"]["alpha"] = {"distribution": "uniform", "lower": 0.3, "upper": 0.55}
    with pytest.raises(study.ConfigError, match=r"parameters.alpha.upper"):
        study.resolve_config(default)


def test_null_removes_a_parameter_and_constant_fixes_one(default):
    default["parameters"]["xi"] = None
    default["parameters"]["Z"] = {"distribution": "constant", "value": 6.0}
    cfg = study.resolve_config(default)
    assert cfg.uncertain_parameters == ("c_hat", "S", "e")
    samples = study.sample(
        study.resolve_config({**default, "N": 4, "sobol": {**default["sobol"], "interval": "bootstrap"}})
    )
    assert study.model_parameters(cfg, samples).Z == 6.0


def test_null_drops_a_key_merged_from_the_default(config_schema, default):
    """A study file is merged onto the default key by key: fixing a parameter keeps the default's lower
    and upper, refused with a message that says to null them; nulled, they are gone."""
    fixed = {"distribution": "constant", "value": 0.0}
    merged = snakemake_merged(default, {"parameters": {"xi": fixed}})
    with pytest.raises(study.ConfigError, match=r"parameters\.xi\.'lower'.*set lower, upper to null"):
        study.resolve_config(merged)
    study_file = {
        "parameters": {"xi": {**fixed, "lower": None, "upper": None}, "S": {"upper": 1.0e10}},
        "scenes": {"ease": {"phi1": {"distribution": "constant", "value": 25.0, "lower": None, "upper": None}}},
    }
    merged = snakemake_merged(default, study_file)
    validate(copy.deepcopy(merged), config_schema)  # the schema takes the nulls too
    for dist, key in (("uniform", "sd"), ("constant", "lower")):
        spec = dict(default["parameters"]["xi"]) if dist == "uniform" else dict(fixed)
        validate({**default, "parameters": {"xi": {**spec, key: None}}}, config_schema)
        with pytest.raises(WorkflowError):  # another distribution's key, as a number
            validate({**default, "parameters": {"xi": {**spec, key: 0.1}}}, config_schema)
    cfg = study.resolve_config(merged)
    assert cfg.parameters["xi"] == fixed
    assert cfg.scene("ease").entry["phi1"] == {"distribution": "constant", "value": 25.0}
    assert cfg.parameters["S"] == {**default["parameters"]["S"], "upper": 1.0e10}  # the same kind: merged
    assert cfg.inputs("ease") == ("c_hat", "S", "Z", "e")


def test_a_default_step_becomes_a_start_from_rest_with_phi0_null(config_schema, default):
    start = {"kind": "from_rest", "phi1": 28.85}
    with pytest.raises(study.ConfigError, match=r"scenes\.erosion\.phi0: .*set phi0 to null"):
        study.resolve_config(snakemake_merged(default, {"scenes": {"erosion": start}}))
    merged = snakemake_merged(default, {"scenes": {"erosion": {**start, "phi0": None}}})
    validate(copy.deepcopy(merged), config_schema)
    assert study.resolve_config(merged).scene("erosion").scene.kind == "from_rest"


@pytest.mark.parametrize("section", ["parameters", "scenes"])
def test_a_section_that_is_not_a_mapping_is_refused_naming_it(default, section):
    with pytest.raises(study.ConfigError, match=f"{section} must be a mapping"):
        study.resolve_config({**default, section: ["xi"]})


def test_user_scene_kinds(default):
    default["scenes"] = {
        "start": {"kind": "from_rest", "phi1": 28.85},
        "stop": {"kind": "arrest", "phi0": 28, "phi1": 20},
    }
    default["parameters"]["alpha"] = {"distribution": "uniform", "lower": 0.37, "upper": 0.42}
    cfg = study.resolve_config(default)
    assert study.scene_outputs(cfg.scene("stop").scene)[-2].name == "t_arrest"


# ------------------------------------------------------------------ one source: granular.study.config.OPTIONS


def test_generated_schema_and_reference_are_committed_as_generated():
    """workflow/schemas/config.schema.json and config/README.md are what OPTIONS writes (regenerate with
    `python -m granular.study.schema`)."""
    from granular.study import schema

    for rel, text in schema.generated_files(ROOT).items():
        assert (ROOT / rel).read_text() == text, f"{rel} differs from OPTIONS: run python -m granular.study.schema"


def test_default_config_sets_every_option_to_its_default(default):
    """config/config.yaml writes out every option, each at the code's default (no third place with its own)."""
    for o in study.OPTIONS:
        *sections, name = o.key.split(".")
        node = default
        for s in sections:
            node = node[s]
        assert name in node, f"config/config.yaml lacks {o.key}"
        assert node[name] == o.default, f"{o.key}: config.yaml says {node[name]!r}, the code's default is {o.default!r}"


def test_reference_documents_every_key():
    text = (ROOT / "config" / "README.md").read_text()
    for o in study.OPTIONS:
        assert f"| `{o.key}` |" in text
    assert "| `scenes.<name>` |" in text and "| `parameters.<name>` |" in text


def _outside_values(o):
    """Values just outside an option's rule (and one of the wrong type)."""
    if o.kind in ("integer", "number"):
        out = ["text"]
        if o.minimum is not None:
            out.append(o.minimum if o.open_min else (o.minimum - 1 if o.kind == "integer" else o.minimum * 0.5 - 1e-3))
        if o.maximum is not None:
            out.append(o.maximum if o.open_max else o.maximum * 2 + 1)
        return out
    if o.kind == "boolean":
        return ["yes", 1]
    if o.kind in ("choice", "wave_speeds"):
        return ["no_such_choice", 3]
    if o.kind == "name":
        return ["", "a/b", 5]
    return [[], [1.5], "0.5"]


@pytest.mark.parametrize("option", study.OPTIONS, ids=lambda o: o.key)
def test_schema_and_resolve_config_refuse_the_same_values(config_schema, default, option):
    """The schema written from OPTIONS and resolve_config reject the same out-of-rule values, and both
    accept the default."""
    *sections, name = option.key.split(".")
    for value in _outside_values(option):
        cfg = copy.deepcopy(default)
        node = cfg
        for s in sections:
            node = node[s]
        node[name] = value
        with pytest.raises(study.ConfigError, match=re.escape(option.key)):
            study.resolve_config(cfg)
        with pytest.raises(WorkflowError):
            validate(copy.deepcopy(cfg), config_schema)


@pytest.mark.parametrize("name", ["..", ".", "a/b", "/abs/path", "../x", "a|b", "a\\b", ".hidden", "", "a b"])
def test_names_that_would_escape_results_or_act_as_patterns_are_refused(config_schema, default, name):
    """Study and scene names become directories of results/ and wildcard values: refused at parse time,
    naming the key, by resolve_config and by the schema alike."""
    cfg = copy.deepcopy(default)
    cfg["study"] = name
    with pytest.raises(study.ConfigError, match=r"^study = .* is not a valid name"):
        study.resolve_config(cfg)
    with pytest.raises(WorkflowError):
        validate(copy.deepcopy(cfg), config_schema)
    cfg = copy.deepcopy(default)
    cfg["scenes"][name] = cfg["scenes"].pop("erosion")
    with pytest.raises(study.ConfigError, match=r"^scenes: .* is not a valid scene name"):
        study.resolve_config(cfg)
    with pytest.raises(WorkflowError):
        validate(copy.deepcopy(cfg), config_schema)


def test_ordinary_names_are_accepted(config_schema, default):
    cfg = copy.deepcopy(default)
    cfg["study"] = "run-2.1_b"
    cfg["scenes"]["steep.er-1"] = cfg["scenes"].pop("erosion")
    assert "steep.er-1" in study.resolve_config(cfg).scenes
    validate(copy.deepcopy(cfg), config_schema)


# ------------------------------------------------------------------ issue 27: the config as a researcher writes it


def _valid_value(o):
    """An option's default (a value inside its rule for one whose default is null)."""
    return {"N_base": 2048, "sobol.target.halfwidth": 0.05, "sobol.target.wall_seconds": 60.0}.get(o.key, o.default)


def _as_text(value):
    """``value`` written as YAML 1.1 leaves a number without a dot, or --config a nested value: as text."""
    if isinstance(value, list):
        return [_as_text(v) for v in value]
    return str(value).lower() if isinstance(value, bool) else str(value)


NUMERIC = [o for o in study.OPTIONS if o.kind in ("integer", "number", "boolean", "levels")]


@pytest.mark.parametrize("option", NUMERIC, ids=lambda o: o.key)
def test_every_number_written_as_text_is_taken_as_that_number(config_schema, default, option):
    """YAML 1.1 reads 1e-10 as text and --config gives nested values as text: every numeric (and
    boolean) option takes such text as the value it writes, and the schema accepts it."""
    *sections, name = option.key.split(".")
    cfg = copy.deepcopy(default)
    node = cfg
    for s in sections:
        node = node[s]
    node[name] = _as_text(_valid_value(option))
    assert node[name] != _valid_value(option)
    validate(copy.deepcopy(cfg), config_schema)
    resolved = study.resolve_config(cfg).config()
    if option.key == "N_base":
        assert resolved["N"] == 2048
        return
    node = resolved
    for s in sections:
        node = node[s]
    assert node[name] == _valid_value(option) and type(node[name]) is type(_valid_value(option))


def test_floats_without_a_dot_in_a_study_file(config_schema, default):
    """The issue's words: ``rtol: 1e-10`` was 'outside the allowed range 1e-14 <= rtol <= 0.01'."""
    text = "rtol: 1e-10\nseparation: {threshold: 1e-3}\nparameters: {S: {lower: 1e6, upper: 1e9}}\nscenes: {ease: {phi1: {upper: 2.75e1}}}"
    given = yaml.safe_load(text)
    assert given["rtol"] == "1e-10"  # YAML 1.1
    cfg = snakemake_merged(default, given)
    validate(copy.deepcopy(cfg), config_schema)
    s = study.resolve_config(cfg)
    assert (s.rtol, s.separation.threshold) == (1e-10, 1e-3)
    assert (s.parameters["S"]["lower"], s.parameters["S"]["upper"]) == (1e6, 1e9)
    assert s.scenes["ease"].entry["phi1"]["upper"] == 27.5


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda c: c.update(rtol="abc"), "rtol = 'abc' is text, not a number"),
        (lambda c: c.update(N="many"), "N = 'many' is text, not a number"),
        (lambda c: c["separation"].update(fail="yes"), "separation.fail = 'yes' is text, not true or false"),
        (lambda c: c["separation"].update(quantiles=["0.5", "most"]), r"separation.quantiles\[1\] = 'most' is text"),
        (lambda c: c["parameters"]["S"].update(lower="big"), "parameters.S.lower = 'big' is text, not a number"),
        (lambda c: c["scenes"]["erosion"].update(phi1="steep"), "scenes.erosion.phi1 = 'steep' is text, not a number"),
    ],
)
def test_text_that_is_not_a_number_is_called_text(default, change, message):
    change(default)
    with pytest.raises(study.ConfigError, match=message):
        study.resolve_config(default)


def test_the_python_api_reads_text_as_the_config_does():
    import granular

    with pytest.raises(study.ConfigError, match="rtol = 'abc' is text, not a number"):
        granular.run_study({"study": "x", "rtol": "abc"})
    assert study.default_study().replace(rtol="1e-10").rtol == 1e-10


def test_N_base_is_N_on_the_command_line(default):
    """Snakemake's --config refuses one-character keys: ``N_base=2048`` sets N, and the study is the one ``N: 2048`` gives."""
    by_alias = study.resolve_config({**default, "N_base": "2048"})
    assert by_alias == study.resolve_config({**default, "N": 2048})
    assert "N_base" not in by_alias.config()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda c: c.update(seeed=1), "unknown config key 'seeed'; did you mean seed?"),
        (lambda c: c.update(rtoll=1), "unknown config key 'rtoll'; did you mean rtol?"),
        (lambda c: c["sobol"].update(bootstraps=9), "unknown config key sobol.'bootstraps'; did you mean bootstrap?"),
        (lambda c: c["sobol"]["target"].update(halfwidht=0.1), "sobol.target.'halfwidht'; did you mean halfwidth?"),
        (lambda c: c["scenes"]["ease"].update(knd="step"), r"scenes.ease.'knd'; did you mean kind\?"),
        (lambda c: c["parameters"].update(alfa=c["parameters"]["e"]), r"parameters.alfa; did you mean alpha\?"),
        (lambda c: c["parameters"]["S"].update(lowr=1e6), r"parameters.S.'lowr' \(did you mean lower\?\)"),
    ],
)
def test_an_unknown_key_at_any_depth_gets_the_nearest_known_one(default, change, message):
    change(default)
    with pytest.raises(study.ConfigError, match=message):
        study.resolve_config(default)
