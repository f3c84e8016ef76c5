"""The study config: every key with its default, its rule and its description, in one table.

:data:`OPTIONS` is the one source. :func:`study_fields` fills the defaults in, applies the rules
(an error names the key, the value and the allowed range) and builds the records of a
:class:`~granular.study.Study` (:func:`granular.study.resolve_config` makes the Study of them);
:func:`json_schema` writes the same rules
as the JSON schema that Snakemake validates against (``workflow/schemas/config.schema.json``) and
:func:`reference_markdown` as ``config/README.md``. Both files are generated
(``python -m granular.study.schema``, :mod:`granular.study.schema`) and a test fails when either differs from this table.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..parameters import Parameters
from ..scenes import FIDELITIES, KINDS, RTOL_RANGE, WAVE_SPEEDS, Scene
from .distributions import (
    ANGLE_DISTRIBUTIONS,
    DISTRIBUTION_KEYS,
    check_angle_distribution,
    check_distribution,
    did_you_mean,
)
from .errors import ConfigError
from .options import NAME_RULE, NULL_TEXT, Option, from_text, is_safe_name
from .outputs import OUTPUT_CHOICES
from .records import (
    ANGLE_ORDER,
    PARAMETER_ORDER,
    SCENE_KEY_ORDER,
    AdaptiveOptions,
    Distribution,
    FigureOptions,
    SeparationOptions,
    SobolOptions,
    StudyScene,
    canonical_entry,
    frozen_mapping,
)
from .targets import TARGET_OPTIONS, check_target_section, target_from
from .validity import validity_problems

STUDY_FIDELITIES = (*FIDELITIES, "adaptive")
#: The config's sections: mappings of options (a study file or :meth:`Study.replace` changes them key by key).
SECTIONS = ("sobol", "separation", "figures", "adaptive")

#: What a study keeps of its scene files (``keep``): all, or the shards' partial sums and the results.
KEEP_CHOICES = ("all", "partials")
#: Fewest base rows per replicate: the convergence record's N/4 prefix keeps 2 rows in each.
MIN_REPLICATE_ROWS = 8


#: Every option of a study, in the order of config/config.yaml. ``scenes`` and ``parameters``, the
#: study's content rather than options, have their own rules (:func:`make_scene`, :func:`check_parameter`).
OPTIONS: tuple[Option, ...] = (
    Option(
        "study",
        "default",
        "name",
        "name of the study; results go to results/{study}/{scene}/ (a study file without it is named after the file)",
    ),
    Option(
        "seed",
        20160524,
        "integer",
        "seeds the Sobol' scrambling, the bootstrap and the audit subsample: same config and seed, same numbers",
        minimum=0,
    ),
    Option(
        "N",
        1024,
        "integer",
        "base sample size, a power of two; N (D + 2) model runs per scene, N (2 D + 2) with second_order",
        minimum=4,
    ),
    Option(
        "N_base",
        None,
        "integer",
        "N under a name that Snakemake's --config takes (it refuses one-character keys):"
        " `--config study=wide N_base=2048`; when set, it replaces N",
        minimum=4,
        nullable=True,
    ),
    Option("second_order", False, "boolean", "also second-order indices S2 (doubles the model runs)"),
    Option(
        "fidelity",
        "adaptive",
        "choice",
        "closed_form, reduced, full, or adaptive (reduced everywhere, full where it matters; docs/study.md)",
        choices=STUDY_FIDELITIES,
    ),
    Option(
        "rtol",
        1e-8,
        "number",
        "relative tolerance of the full model's integrator (fidelity full and adaptive)",
        minimum=RTOL_RANGE[0],
        maximum=RTOL_RANGE[1],
    ),
    Option(
        "wave_speed",
        "isothermal",
        "choices",
        "flow wave speed of deposition scenes: isothermal, isentropic or a list of both (kept apart along"
        " the wave_speed dim)",
        choices=WAVE_SPEEDS,
    ),
    Option(
        "shards",
        1,
        "integer",
        "evaluation jobs per scene (whole Sobol' blocks each). 1: each scene is one job (design, model runs,"
        " analysis, figures); more: a sample job, that many evaluation jobs, a gather and an analysis job."
        " Raise it on a cluster or for large N (locally each job pays ~1 s of imports)",
        minimum=1,
    ),
    Option(
        "invalid_samples",
        "refuse",
        "choice",
        "refuse a parameter box that crosses a validity limit, or drop the whole Sobol' blocks that hold an"
        " invalid or failed sample (counted in sobol.nc, stated in the figures)",
        choices=("refuse", "drop"),
    ),
    Option(
        "keep",
        "all",
        "choice",
        "all: every file stays; partials (shards > 1, no sobol.target): samples.nc, ensemble.nc and the shards'"
        " rows and runs are removed once analyse has read them, the shards' partial sums (partials/NNN.nc)"
        " and the results stay (for the largest N)",
        choices=KEEP_CHOICES,
    ),
    Option("dummy_parameter", True, "boolean", "add a parameter the model ignores; its index is the noise floor"),
    Option(
        "progress_seconds",
        10.0,
        "number",
        "a shard logs its progress this often once it has run for a second",
        minimum=0.0,
        open_min=True,
    ),
    Option(
        "sobol.confidence_level",
        0.95,
        "number",
        "level of the confidence intervals",
        minimum=0.0,
        maximum=1.0,
        open_min=True,
        open_max=True,
    ),
    Option(
        "sobol.interval",
        "replicates",
        "choice",
        "replicates: the N base rows are sobol.replicates independent scramblings and the interval is"
        " Student-t on their spread (calibrated; docs/study.md); bootstrap: one scrambling and SALib's"
        " bootstrap (too wide on a scrambled Sobol' design, kept for comparison)",
        choices=("replicates", "bootstrap"),
    ),
    Option(
        "sobol.replicates",
        4,
        "integer",
        "independent scramblings R of N / R base rows each (interval replicates): a power of two with N / R >= 8",
        minimum=2,
    ),
    Option("sobol.bootstrap", 200, "integer", "bootstrap resamples (interval bootstrap)", minimum=2),
    Option(
        "sobol.transform",
        "none",
        "choice",
        "none, or log10: indices of the logarithm of each output",
        choices=("none", "log10"),
    ),
    Option(
        "sobol.outputs",
        "standard",
        "choices",
        "the outputs that get Sobol' indices: standard (t_wave, t_flow, tau_lin, t_wave_over_t_flow; at fidelity"
        " full also t_bed, t_flow_minus_t_flow_reduced) and/or single outputs (t_wave is t_e or t_d, bed_change"
        " eroded_depth or deposit), in the order given",
        choices=OUTPUT_CHOICES,
    ),
    *TARGET_OPTIONS,
    Option(
        "separation.threshold",
        0.01,
        "number",
        "the claim: t_wave / t_flow below this in every valid sample ('much shorter' = two orders of magnitude)",
        minimum=0.0,
        open_min=True,
    ),
    Option(
        "separation.quantiles",
        [0.5, 0.9, 0.99, 0.999],
        "levels",
        "quantile levels of the ratio recorded in separation.nc",
        minimum=0.0,
        maximum=1.0,
    ),
    Option("separation.n_worst", 10, "integer", "worst cases stored with their parameter values", minimum=1),
    Option("separation.bins", 10, "integer", "equal-probability bins per input for the worst ratio in each", minimum=1),
    Option(
        "separation.fail",
        False,
        "boolean",
        "true: the run fails (after writing separation.nc) when the claim does not hold in some scene",
    ),
    Option(
        "figures.format",
        "png",
        "choice",
        "file format of the study's figures (png, pdf or svg)",
        choices=("png", "pdf", "svg"),
    ),
    Option(
        "adaptive.threshold",
        0.01,
        "number",
        "the full model runs on Sobol' blocks with t_wave / t_flow above this; also judges the bed"
        " (t_bed > threshold t_flow: the bed lags)",
        minimum=0.0,
        open_min=True,
    ),
    Option(
        "adaptive.audit_fraction",
        0.01,
        "number",
        "the full model also runs on this seeded fraction of the Sobol' blocks (at least one when positive),"
        " and everywhere if that audit finds the bed lagging where the ratio said it keeps up",
        minimum=0.0,
        maximum=1.0,
    ),
)
OPTION = {o.key: o for o in OPTIONS}


def _nested_defaults() -> dict:
    out: dict = {}
    for o in OPTIONS:
        *sections, name = o.key.split(".")
        node = out
        for s in sections:
            node = node.setdefault(s, {})
        node[name] = copy.deepcopy(o.default)
    return {**out, "scenes": {}, "parameters": {}}


#: Every key the study understands, with its default (built from :data:`OPTIONS`). An unknown key
#: anywhere is an error that names it.
DEFAULTS: dict = _nested_defaults()


def study_fields(config: Mapping) -> dict:
    """Fill defaults into ``config``, check it and return the fields of the :class:`~granular.study.Study`
    it describes, its sections and inputs as records (:func:`granular.study.resolve_config` documents
    the rules)."""
    cfg = checked_options(config)
    written = list(cfg["scenes"])  # errors follow the file's order; the study, the canonical one
    scenes = {
        n: study_scene(n, canonical_entry(e, SCENE_KEY_ORDER), cfg["wave_speed"]) for n, e in cfg["scenes"].items()
    }
    inputs = {n: check_parameter(n, canonical_entry(e)) for n, e in cfg["parameters"].items()}
    order = {n: i for i, n in enumerate(PARAMETER_ORDER)}
    names = sorted(cfg["parameters"], key=order.get)
    cfg["parameters"] = {n: canonical_entry(cfg["parameters"][n]) for n in names}
    cfg["scenes"] = {n: canonical_entry(cfg["scenes"][n], SCENE_KEY_ORDER) for n in sorted(cfg["scenes"])}
    cfg["separation"]["quantiles"] = [float(q) for q in cfg["separation"]["quantiles"]]
    uncertain = any(not d.constant for d in inputs.values())
    for name in written:
        if not (uncertain or scenes[name].angles):
            raise ConfigError(
                f"scenes.{name}: nothing is uncertain in this scene: give a parameter under parameters: or"
                f" the scene's phi1 (or phi0) a distribution"
            )
    for name in written:
        problems = validity_problems(cfg, name)
        if problems and cfg["invalid_samples"] == "refuse":
            raise ConfigError(
                f"scenes.{name}: the parameter box crosses the model's validity limits: "
                + "; ".join(problems)
                + ". Change the bound named, or set invalid_samples: drop to drop the Sobol' blocks affected"
            )
    check_keep(cfg["keep"], cfg["shards"], cfg["sobol"]["target"]["halfwidth"])
    sec = {k: cfg[k] for k in SECTIONS}
    return dict(
        name=cfg["study"],
        seed=cfg["seed"],
        N=cfg["N"],
        second_order=cfg["second_order"],
        fidelity=cfg["fidelity"],
        rtol=float(cfg["rtol"]),
        wave_speed=tuple(cfg["wave_speed"]),
        shards=cfg["shards"],
        invalid_samples=cfg["invalid_samples"],
        keep=cfg["keep"],
        dummy_parameter=cfg["dummy_parameter"],
        progress_seconds=float(cfg["progress_seconds"]),
        sobol=SobolOptions(
            **{**sec["sobol"], "outputs": tuple(sec["sobol"]["outputs"]), "target": target_from(sec["sobol"]["target"])}
        ),
        separation=SeparationOptions(**{**sec["separation"], "quantiles": tuple(sec["separation"]["quantiles"])}),
        figures=FigureOptions(**sec["figures"]),
        adaptive=AdaptiveOptions(**sec["adaptive"]),
        distributions=MappingProxyType({n: inputs[n] for n in names}),
        scenes=MappingProxyType({n: scenes[n] for n in sorted(scenes)}),
        resolved=frozen_mapping(cfg),
    )


def check_keep(keep: str, shards: int, halfwidth) -> None:
    """``keep: partials`` needs the files it drops to be intermediate: a sharded study at a fixed N."""
    if keep == "partials" and (shards < 2 or halfwidth is not None):
        why = f"shards = {shards}" if shards < 2 else f"sobol.target.halfwidth = {halfwidth}"
        raise ConfigError(
            f"keep = 'partials' needs shards >= 2 and sobol.target.halfwidth null (here {why}): only a sharded"
            " study at a fixed N computes its results from the shards' partial sums; use keep: all"
        )


def checked_options(config: Mapping) -> dict:
    """``config`` merged onto :data:`DEFAULTS` with every option checked, its scene and parameter entries
    cleaned of null keys (:func:`_entry`); the entries themselves are checked by :func:`study_fields`."""
    cfg = merge_onto(DEFAULTS, _known_keys(DEFAULTS, config, ""))
    base_N = OPTION["N_base"].check(cfg.pop("N_base"))
    if base_N is not None:  # the command line's spelling of N: not kept, so both spellings give one study
        cfg["N"] = base_N
    for o in OPTIONS:
        if o.key == "N_base":
            continue
        *sections, name = o.key.split(".")
        node = cfg
        for s in sections:
            node = node[s]
        node[name] = o.check(node[name])
        if o.key == "N" and cfg["N"] & (cfg["N"] - 1):
            N = cfg["N"]
            lo, hi = 2 ** int(math.floor(math.log2(N))), 2 ** int(math.ceil(math.log2(N)))
            raise ConfigError(f"N = {N} is not a power of two (the Sobol' sequence needs one); use {lo} or {hi}")
        if o.key == "shards" and cfg["shards"] > cfg["N"]:
            raise ConfigError(
                f"shards = {cfg['shards']} exceeds N = {cfg['N']}: each shard needs at least one Sobol' block"
            )
    R = cfg["sobol"]["replicates"]
    if cfg["sobol"]["interval"] == "replicates" and (R & (R - 1) or cfg["N"] // R < MIN_REPLICATE_ROWS):
        raise ConfigError(
            f"sobol.replicates = {R} must be a power of two with N / replicates >= {MIN_REPLICATE_ROWS}"
            f" base rows each (N = {cfg['N']}: replicates 2 .. {max(2, cfg['N'] // MIN_REPLICATE_ROWS)})"
        )
    check_target_section(cfg)
    for section in ("scenes", "parameters"):
        if not isinstance(cfg[section], Mapping):
            raise ConfigError(f"{section} must be a mapping of names to entries, got {cfg[section]!r}")
        entries = {k: _entry(v, f"{section}.{k}") for k, v in cfg[section].items()}
        cfg[section] = {k: v for k, v in entries.items() if v is not None}
    if not cfg["scenes"]:
        raise ConfigError("scenes: the study needs at least one scene")
    return cfg


def unnamed_study_name(user_config: Mapping, files: list[str]) -> str | None:
    """The name of a run whose own settings (``user_config``: what its study files and ``--config``
    set, before the default study is merged in) do not set ``study``; None when they do, or when they
    set nothing (the default study itself).

    Such a study is named after its last study file (``my_study.yaml`` -> ``my_study``), so it never
    writes into the default study's ``results/default/``; ``--config`` settings without a file and
    without ``study`` are refused (ConfigError), there being no file to name the study after.
    """
    if not user_config or "study" in user_config:
        return None
    if not files:
        raise ConfigError(
            "study: --config changes the default study but does not name it, so it would replace"
            " results/default/; add study=NAME (a name of letters, digits, '_', '-' and '.')"
        )
    stem = Path(files[-1]).stem  # ease.narrow.yaml -> ease.narrow: names differ where files do
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", stem).lstrip(".") or "study"
    if name == DEFAULTS["study"]:
        raise ConfigError(
            f"study: the study file {files[-1]} sets no study name and is named {stem!r}, the default"
            " study's: set study: NAME in it so that it does not replace results/default/"
        )
    return name


#: The keys of scene and parameter entries that hold a number (a scene's angle: or a distribution).
NUMBER_KEYS = frozenset({"phi0", "phi1"}.union(*DISTRIBUTION_KEYS.values()))


def _entry(entry, where: str):
    """A scene or parameter entry without its keys set to null (and an angle's distribution without
    its null keys), its numbers written as text read as numbers (:func:`~granular.study.options.from_text`,
    as for every option); None for an entry set to null. A study file is merged onto the default
    study key by key (Snakemake's ``--configfile``), so ``null`` is how it drops a key of the default's
    entry, e.g. the ``lower`` and ``upper`` of a uniform parameter it makes constant."""
    if entry is None or (isinstance(entry, str) and entry.strip() in NULL_TEXT):
        return None
    if not isinstance(entry, Mapping):
        return entry
    out = {}
    for key, value in entry.items():
        if key in NUMBER_KEYS:
            value = _entry(value, f"{where}.{key}") if isinstance(value, Mapping) else value
            value = from_text(f"{where}.{key}", value, "number", nullable=True)
        if value is not None:
            out[key] = value
    return out


def merge_onto(default: Mapping, given: Mapping) -> dict:
    """``given`` merged onto ``default`` key by key at every depth, as Snakemake merges ``--configfile``
    (a mapping updates a mapping; anything else, ``null`` included, replaces what was there)."""
    out = copy.deepcopy(dict(default))
    for key, value in given.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_onto(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _known_keys(defaults: Mapping, given: Mapping, where: str) -> dict:
    """``given`` with every key known to ``defaults`` (ConfigError naming the first unknown one), its
    sections mappings, and a section set to null left out (so it keeps its defaults)."""
    if not isinstance(given, Mapping):
        raise ConfigError(f"{where.rstrip('.') or 'config'} must be a mapping, got {given!r}")
    unknown = set(given) - set(defaults)
    if unknown:
        key = sorted(unknown)[0]
        raise ConfigError(unknown_key(f"{where}{key!r}", key, defaults))
    out = {}
    for key, value in given.items():
        if isinstance(defaults[key], dict) and value is None:
            continue
        if isinstance(defaults[key], dict) and defaults[key]:  # a section: its keys are known too
            value = _known_keys(defaults[key], value, f"{where}{key}.")
        out[key] = value
    return out


#: How close (difflib's ratio) an unknown key must be to a known one to be suggested: 'seeed' -> seed, 'alfa' -> alpha.
KEY_CUTOFF = 0.6


def unknown_key(where: str, key, known) -> str:
    """The refusal of an unknown key: the key first, the nearest known one if there is one, then the known keys."""
    return f"unknown config key {where}{_nearest(key, known)}keys here: {', '.join(known)}"


def _nearest(key, known) -> str:
    """``"; did you mean seed? Known "`` for a key close to a known one, ``"; known "`` otherwise."""
    hint = did_you_mean(key, list(known), cutoff=KEY_CUTOFF)
    return f"{hint} Known " if hint else "; known "


def make_scene(name: str, spec: Mapping) -> Scene:
    """The ``Scene`` of config entry ``scenes.<name>`` (kind step, from_rest or arrest; angles in degrees).

    An angle is a number or a distribution (as under ``parameters:``, in degrees). An uncertain angle
    is represented by the corners of the scene's angle box, so the scene's regime and label cover the
    whole box (:meth:`~granular.study.StudyScene.sampled` gives the scene of some samples).
    """
    return _scene_and_angles(name, spec)[0]


def study_scene(name: str, entry: Mapping, wave_speed) -> StudyScene:
    """The record of scene ``name`` (its entry checked, in canonical key order): its Scene over the box, the
    distributions of its uncertain angles, and the wave speeds it runs at (none for an erosion scene)."""
    scene, angles = _scene_and_angles(name, entry)
    speeds = None if scene.regime == "erosion" else tuple(wave_speed)
    return StudyScene(name, frozen_mapping(entry), scene, MappingProxyType(angles), speeds)


def _scene_and_angles(name: str, spec: Mapping) -> tuple[Scene, dict[str, Distribution]]:
    """The Scene of a scene entry over its angle box and its uncertain angles' distributions (design order)."""
    where = f"scenes.{name}"
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{where} must be a mapping with kind, phi0, phi1; got {spec!r}")
    unknown = set(spec) - set(SCENE_KEY_ORDER)
    if unknown:
        key = sorted(unknown)[0]
        raise ConfigError(unknown_key(f"{where}.{key!r}", key, SCENE_KEY_ORDER))
    if not is_safe_name(name):
        raise ConfigError(f"scenes: {name!r} is not a valid scene name: {NAME_RULE}")
    kind = spec.get("kind", "step")
    if kind not in KINDS:
        raise ConfigError(f"{where}.kind = {kind!r} is not one of {KINDS}")
    try:
        if kind == "from_rest":
            if "phi0" in spec:
                raise ConfigError(
                    f"{where}.phi0: a from_rest scene takes no phi0 (tan phi0 = alpha; if merged from the default"
                    " study, which a study file extends key by key, set phi0 to null)"
                )
            phi1, dist1 = _angle(spec, "phi1", where)
            return Scene.from_rest(phi1=phi1), {} if dist1 is None else {"phi1": dist1}
        (phi0, dist0), (phi1, dist1) = _angle(spec, "phi0", where), _angle(spec, "phi1", where)
        _check_one_regime(kind, phi0, phi1, where)
        if np.ndim(phi0) and np.ndim(phi1):
            # every combination of the two ranges' ends: the regime must hold over the whole box
            phi0, phi1 = (np.array(x) for x in np.meshgrid(phi0, phi1, indexing="ij"))
            phi0, phi1 = phi0.ravel(), phi1.ravel()
        angles = {k: d for k, d in zip(ANGLE_ORDER, (dist0, dist1), strict=True) if d is not None}
        return getattr(Scene, kind)(phi0=phi0, phi1=phi1), angles
    except ValueError as err:
        if isinstance(err, ConfigError):
            raise
        raise ConfigError(f"{where}: {err}") from err


def _angle(spec, key, where) -> tuple[float | np.ndarray, Distribution | None]:
    """A fixed angle as a float; an uncertain one as the array (lower, upper) of its range, with its
    distribution."""
    if key not in spec:
        raise ConfigError(f"{where}.{key} is missing (an angle in degrees)")
    v = spec[key]
    if isinstance(v, Mapping):
        dist = check_angle_distribution(v, f"{where}.{key}")
        if dist.constant:
            return float(dist.value), None
        return np.array([float(dist.lower), float(dist.upper)]), dist
    if not isinstance(v, int | float) or isinstance(v, bool):
        raise ConfigError(
            f"{where}.{key} = {v!r} must be an angle in degrees or a distribution ({', '.join(ANGLE_DISTRIBUTIONS)})"
        )
    return float(v), None


def _check_one_regime(kind, phi0, phi1, where) -> None:
    """A step erodes in every sample or deposits in every sample: its phi0 and phi1 ranges do not overlap."""
    lo0, hi0, lo1, hi1 = float(np.min(phi0)), float(np.max(phi0)), float(np.min(phi1)), float(np.max(phi1))
    if kind != "step" or (np.ndim(phi0) == 0 and np.ndim(phi1) == 0):
        return
    if lo1 > hi0 or hi1 < lo0:
        return
    k0 = f"{where}.phi0" + ("" if np.ndim(phi0) == 0 else " (lower, upper)")
    k1 = f"{where}.phi1" + ("" if np.ndim(phi1) == 0 else " (lower, upper)")
    raise ConfigError(
        f"{k1} = {lo1:g}..{hi1:g} deg overlaps {k0} = {lo0:g}..{hi0:g} deg: some samples would erode and others"
        f" deposit, and a scene keeps one regime. Keep {where}.phi1 above {hi0:g} deg (erosion) or below"
        f" {lo0:g} deg (deposition), or split the scene in two"
    )


def check_parameter(name: str, spec) -> Distribution:
    """The distribution of ``parameters.<name>``, checked: a known parameter, a known distribution with its
    keys, finite bounds inside the model."""
    where = f"parameters.{name}"
    if name not in Parameters.names():
        known = Parameters.names()
        raise ConfigError(f"unknown parameter {where}{_nearest(name, known)}parameters: {', '.join(known)}")
    dist = check_distribution(spec, where)
    ends = {"value": dist.value} if dist.constant else {"lower": dist.lower, "upper": dist.upper}
    for key, v in ends.items():
        try:
            Parameters.check(name, v)
        except ValueError as err:
            raise ConfigError(f"{where}.{key}: {err}") from err
    return dist


#: The default study: config/config.yaml of the repository (the workflow's configfile), shipped
#: inside the package as ``default_study.yaml`` so that an installed package has it too
#: (``python -m granular.study.schema`` writes the copy; a test fails when the two differ).
DEFAULT_STUDY_FILE = "default_study.yaml"


def default_study_text() -> str:
    """The text of the default study file shipped with the package."""
    from importlib import resources

    return resources.files("granular.study").joinpath(DEFAULT_STUDY_FILE).read_text()
