"""The study config's rules written for tools: the JSON schema Snakemake validates against and config/README.md.

Both are generated from :data:`granular.study.config.OPTIONS` (``python -m granular.study.schema``
rewrites them); a test fails when the committed files differ from what this module writes.
"""

from __future__ import annotations

from pathlib import Path

from ..parameters import Parameters
from ..scenes import KINDS
from .config import DEFAULT_STUDY_FILE, OPTIONS
from .distributions import ANGLE_DISTRIBUTIONS, DISTRIBUTION_KEYS
from .options import BOOLEAN_TEXT, INTEGER_TEXT, NAME_PATTERN, NAME_RULE, NULL_TEXT, NUMBER_TEXT, Option

SCHEMA_PATH = Path("workflow") / "schemas" / "config.schema.json"
REFERENCE_PATH = Path("config") / "README.md"
DEFAULT_STUDY_PATH = Path("config") / "config.yaml"
#: The package's copy of the default study (importlib.resources finds it in an installed package).
PACKAGED_STUDY_PATH = Path("granular") / "study" / DEFAULT_STUDY_FILE


#: A number, a boolean or null written as text (YAML 1.1 reads ``1e-10`` as text; ``--config`` gives
#: nested values as text): accepted as granular.study.options.from_text reads them. A schema cannot
#: read the text, so the range of a number given as text is checked by resolve_config alone.
NUMBER_AS_TEXT = {"type": "string", "pattern": NUMBER_TEXT}
NULL = {"anyOf": [{"type": "null"}, {"enum": list(NULL_TEXT)}]}


def _number(**bounds) -> dict:
    """A number within ``bounds`` (JSON schema keywords), or written as text."""
    return {"anyOf": [{"type": "number", **bounds}, NUMBER_AS_TEXT]}


def _option_schema(o: Option) -> dict:
    out: dict = {"description": o.description, "default": o.default}
    if o.kind in ("integer", "number"):
        plain: dict = {"type": o.kind}
        for bound, is_open, inclusive, strict in (
            (o.minimum, o.open_min, "minimum", "exclusiveMinimum"),
            (o.maximum, o.open_max, "maximum", "exclusiveMaximum"),
        ):
            if bound is not None:
                plain[strict if is_open else inclusive] = bound
        text = {"type": "string", "pattern": INTEGER_TEXT} if o.kind == "integer" else NUMBER_AS_TEXT
        out["anyOf"] = [plain, text]
    elif o.kind == "boolean":
        out["anyOf"] = [{"type": "boolean"}, {"enum": list(BOOLEAN_TEXT)}]
    elif o.kind == "choice":
        out["enum"] = list(o.choices)
    elif o.kind == "name":
        out.update(type="string", pattern=NAME_PATTERN)
    elif o.kind == "choices":
        choices = list(o.choices)
        out["oneOf"] = [
            {"enum": choices},
            {"type": "array", "minItems": 1, "uniqueItems": True, "items": {"enum": choices}},
        ]
    elif o.kind == "levels":
        out.update(type="array", minItems=1, items=_number(minimum=o.minimum, maximum=o.maximum))
    if o.nullable:
        out["anyOf"] = [*out["anyOf"], *NULL["anyOf"]]
    return out


def _null_keys(keys) -> dict:
    """The other distributions' keys, each allowed as null: a study file merged onto the default
    study drops the keys of the default's entry that way (e.g. lower and upper of a parameter it fixes)."""
    every = {k for ks in DISTRIBUTION_KEYS.values() for k in ks}
    return {k: NULL for k in sorted(every - set(keys))}


def _parameter_schema() -> dict:
    variants = [NULL]
    for dists in (("uniform", "loguniform"), ("truncnormal",), ("lognormal",), ("constant",)):
        keys = DISTRIBUTION_KEYS[dists[0]]
        props: dict = {"distribution": {"enum": list(dists)} if len(dists) > 1 else {"const": dists[0]}}
        props.update(_null_keys(keys))
        props.update({k: _number() for k in keys})
        for positive in ("sd", "median", "sigma"):
            if positive in keys:
                props[positive] = _number(exclusiveMinimum=0)
        variants.append(
            {"type": "object", "additionalProperties": False, "required": ["distribution", *keys], "properties": props}
        )
    return {
        "type": "object",
        "description": "the uncertain parameters (the others keep the paper's values): name -> distribution",
        "propertyNames": {"enum": list(Parameters.names())},
        "additionalProperties": {"oneOf": variants},
    }


def _scene_schema() -> dict:
    number = _number(exclusiveMinimum=0, exclusiveMaximum=90)
    variants = [number]
    for dist in ANGLE_DISTRIBUTIONS:
        keys = DISTRIBUTION_KEYS[dist]
        props: dict = {"distribution": {"const": dist}}
        props.update(_null_keys(keys))
        props.update({k: number for k in keys})
        if "sd" in keys:
            props["sd"] = _number(exclusiveMinimum=0)
        variants.append(
            {"type": "object", "additionalProperties": False, "required": ["distribution", *keys], "properties": props}
        )
    angle = {
        "description": "an angle in degrees, or its distribution (an uncertain input); null drops one merged from"
        " the default study",
        "oneOf": [*variants, NULL],
    }
    scene = {
        "type": "object",
        "additionalProperties": False,
        "required": ["kind", "phi1"],
        "properties": {"kind": {"enum": list(KINDS)}, "phi0": angle, "phi1": angle},
    }
    return {
        "type": "object",
        "description": "the scenes of the study: name -> {kind, phi0, phi1} (angles in degrees, each a number"
        " or a distribution)",
        "minProperties": 1,
        "propertyNames": {"pattern": NAME_PATTERN},
        "additionalProperties": {"oneOf": [NULL, scene]},
    }


def json_schema() -> dict:
    """The JSON schema of a study config, from :data:`OPTIONS` (what workflow/schemas/config.schema.json holds)."""
    props: dict = {}
    for o in OPTIONS:
        *sections, name = o.key.split(".")
        node = props
        for s in sections:
            node = node.setdefault(s, {"type": "object", "additionalProperties": False, "properties": {}})
            node = node["properties"]
        node[name] = _option_schema(o)
    props["scenes"] = _scene_schema()
    props["parameters"] = _parameter_schema()
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "description": "A granular study config. Generated from granular.study.config.OPTIONS by"
        " `python -m granular.study.schema`; do not edit by hand. The rules a schema cannot express"
        " (N a power of two, lower < upper, the validity box of each scene, the range of a number"
        " written as text such as 1e-10, which YAML 1.1 reads as text) are checked by"
        " granular.study.resolve_config.",
        "type": "object",
        "additionalProperties": False,
        "properties": props,
        "required": ["scenes", "parameters"],
    }


def _md_value(v) -> str:
    if isinstance(v, bool):
        return f"`{str(v).lower()}`"
    return f"`{v}`"


def _rule_text(o: Option) -> str:
    return _plain_rule_text(o) + (" or `null`" if o.nullable else "")


def _plain_rule_text(o: Option) -> str:
    if o.kind == "integer":
        return f"integer >= {o.minimum}" + (", a power of two" if o.key == "N" else "")
    if o.kind == "number":
        return o.range_text()
    if o.kind == "boolean":
        return "true or false"
    if o.kind in ("choice", "choices"):
        text = " \\| ".join(f"`{c}`" for c in o.choices)
        return text + (" or a list of them" if o.kind == "choices" else "")
    if o.kind == "name":
        return NAME_RULE
    return f"non-empty list of numbers in [{o.minimum:g}, {o.maximum:g}]"


def reference_markdown() -> str:
    """config/README.md: every key with its default, its rule and its meaning, from :data:`OPTIONS`."""
    lines = [
        "# Config reference",
        "",
        "<!-- Generated from granular.study.config.OPTIONS by `python -m granular.study.schema`; do not edit. -->",
        "",
        "A study is one YAML file. `snakemake -c2` runs `config/config.yaml`, the default study;",
        "`snakemake -c2 --configfile my_study.yaml` merges yours onto it, so yours needs only what differs.",
        "Set an entry to `null` to remove it (a scene, or an uncertain parameter, which then keeps the paper's",
        "value). The merge is key by key, so an entry keeps the default's keys it does not set; `null` drops one,",
        "e.g. `xi: {distribution: constant, value: 0.0, lower: null, upper: null}` fixes a uniform parameter.",
        "Every key is checked when the workflow is parsed, before any job runs: a wrong key or value",
        "stops the run with a message that names the key, the value and the allowed range.",
        "A number may be written as `1e-10`: YAML 1.1 (PyYAML, Snakemake) reads it as text, and the study",
        "takes text where a number, `true`/`false` or `null` is expected for the value it writes (so do",
        "nested values given with `--config`, which Snakemake passes as text); other text there is refused.",
        "On the command line: `snakemake -c2 --config study=wide N_base=2048 'sobol={target: {halfwidth: 1e-2}}'`",
        "(Snakemake refuses one-character keys such as `N`; `N_base` is its name there).",
        "",
        "| key | default | allowed | meaning |",
        "|---|---|---|---|",
    ]
    for o in OPTIONS:
        lines.append(f"| `{o.key}` | {_md_value(o.default)} | {_rule_text(o)} | {o.description} |")
    kinds = " \\| ".join(f"`{k}`" for k in KINDS)
    dists = "; ".join(f"`{{distribution: {d}, {', '.join(k)}}}`" for d, k in DISTRIBUTION_KEYS.items())
    angle_dists = "; ".join(f"`{{distribution: {d}, {', '.join(DISTRIBUTION_KEYS[d])}}}`" for d in ANGLE_DISTRIBUTIONS)
    lines += [
        f"| `scenes.<name>` | (none) | `kind`: {kinds}; `phi0`, `phi1` in degrees, each a number or"
        f" {angle_dists}"
        " | `{kind: step, phi0, phi1}`, `{kind: from_rest, phi1}` or `{kind: arrest, phi0, phi1}`; the name"
        " becomes a directory of results/{study}/. An angle given as a distribution is an uncertain input of"
        " the scene (`phi0`, `phi1` in samples.nc, ensemble.nc, sobol.nc and separation.nc); a step keeps one"
        " regime, so its phi0 and phi1 ranges may not overlap |",
        f"| `parameters.<name>` | (none) | {dists} | an uncertain parameter, named as in"
        f" `granular.Parameters.names()`: {', '.join(Parameters.names())} |",
        "",
        "## The validity box",
        "",
        "For every scene, tan φ1 and tan φ0 must lie below the dense limit k(e) of Eq. (16) for every e in",
        "the box (k falls with e: k(0.6) = 0.580, k(0.62) = 0.567, and k(e) = tan 29° at e = 0.640); a step",
        "needs tan φ0 > α (a flow before the step) and tan φ1 > α (no arrest), an arrest scene tan φ1 ≤ α.",
        "Where an angle is a distribution, the whole angle range is checked (its upper end against k, its",
        "lower end against α). A box that crosses a limit is refused with a message naming the bound to",
        "change (`parameters.e.upper`, `scenes.<name>.phi1.upper`, ...), unless `invalid_samples: drop`.",
        "",
        "## The default study",
        "",
        "`config/config.yaml` sets every option to the default above and adds the study's content: the",
        "paper's two steps (erosion 28° → 29°, deposition 28° → 27°), two scenes that span the slopes",
        "(`ease`: 28° → φ1 uniform in [22°, 27.5°]; `steepen`: 28° → φ1 uniform in [28.5°, 29.5°]) and",
        "five uncertain parameters, each range explained in a comment beside it.",
        "",
    ]
    return "\n".join(lines)


def generated_files(root: str | Path = ".") -> dict[Path, str]:
    """The generated files, relative to the repository ``root``, with their text: the schema and
    config/README.md from :data:`OPTIONS`, and the package's copy of config/config.yaml."""
    import json

    # JSON, not YAML: Snakemake parses the schema at every start (each job on a cluster too), and its
    # YAML parser is pure Python (docs/performance.md)
    schema = json.dumps(json_schema(), indent=2, ensure_ascii=False) + "\n"
    packaged = (Path(root) / DEFAULT_STUDY_PATH).read_text()
    return {SCHEMA_PATH: schema, REFERENCE_PATH: reference_markdown(), PACKAGED_STUDY_PATH: packaged}


def main(root: str | Path = ".") -> None:
    """Write the generated files (schema, config/README.md, the packaged default study) under ``root``."""
    from .. import io

    for rel, text in generated_files(root).items():
        io.write_text(text, Path(root) / rel)
        print(f"wrote {rel}")


if __name__ == "__main__":
    main()
