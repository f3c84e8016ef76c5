"""What a scene produces: the ensemble variables it can have, the outputs analysed, its wave speeds.

A scene switches on only the effects it needs, so its files hold only what it can have: t_e belongs
to erosion scenes, t_d to deposition scenes, t_arrest to arrest scenes, the full model's evidence to
the fidelities that run it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..scenes import Scene
from .attrs import effect_order
from .errors import ConfigError

if TYPE_CHECKING:
    import xarray as xr

    from .spec import Study


@dataclass(frozen=True)
class Output:
    """An output the study analyses: an ensemble variable, or the ratio or difference of two.

    ``name`` is its label in sobol.nc (``t_e_over_t_flow``); ``parts`` the ensemble variables it is
    computed from; ``combine`` how (``variable``, ``ratio`` or ``difference``).
    """

    name: str
    parts: tuple[str, ...]
    combine: str = "variable"

    @classmethod
    def variable(cls, name: str) -> Output:
        """The ensemble variable ``name`` itself."""
        return cls(name, (name,))

    @classmethod
    def ratio(cls, num: str, den: str) -> Output:
        """The ratio ``num / den`` of two ensemble variables, named ``<num>_over_<den>``."""
        return cls(f"{num}_over_{den}", (num, den), "ratio")

    @classmethod
    def difference(cls, a: str, b: str) -> Output:
        """The difference ``a - b`` of two ensemble variables, named ``<a>_minus_<b>``."""
        return cls(f"{a}_minus_{b}", (a, b), "difference")

    def values(self, ensemble: xr.Dataset) -> xr.DataArray:
        """The output's values in ``ensemble`` (ratios and differences computed from their parts)."""
        if self.combine == "variable":
            return ensemble[self.name]
        a, b = (ensemble[p] for p in self.parts)
        if self.combine == "ratio":
            da = a / b
            da.attrs = {"long_name": f"{self.parts[0]} / {self.parts[1]}", "units": "1"}
        else:
            da = a - b
            da.attrs = {"long_name": f"{self.parts[0]} - {self.parts[1]}", "units": a.attrs.get("units", "1")}
        return da


#: What ``sobol.outputs`` may list: ``standard`` (the scene's usual outputs, below) and single outputs,
#: named for every scene alike where scenes differ (``t_wave``: t_e or t_d; ``bed_change``:
#: eroded_depth or deposit).
OUTPUT_CHOICES = (
    "standard",
    "t_wave",
    "t_flow",
    "tau_lin",
    "t_arrest",
    "t_wave_over_t_flow",
    "q0",
    "H0",
    "q_inf",
    "H_inf",
    "bed_change",
    "t_bed",
    "t_flow_minus_t_flow_reduced",
)


def scene_outputs(
    scene: Scene, fidelity: str = "reduced", transform: str = "none", chosen: tuple[str, ...] = ("standard",)
) -> list[Output]:
    """The outputs whose Sobol' indices the study computes for a scene: those ``chosen`` (``sobol.outputs``)
    that the scene has, in that order, each once.

    ``standard``: the wave time (t_e or t_d), t_flow, tau_lin (t_arrest in arrest scenes) and the ratio
    t_wave / t_flow; at fidelity ``full`` also t_bed and ``t_flow_minus_t_flow_reduced``, what the
    bed transient adds to t_flow (the only place xi, S and Z can act on it; left out with
    ``transform: log10``, being of either sign).
    """
    out: list[Output] = []
    for name in chosen:
        for one in STANDARD_OUTPUTS if name == "standard" else (name,):
            o = chosen_output(one, scene, fidelity, transform)
            if o is not None and o not in out:
                out.append(o)
    return out


#: What ``standard`` stands for, in order; each scene keeps those it has (:func:`chosen_output`).
STANDARD_OUTPUTS = (
    "t_wave",
    "t_flow",
    "tau_lin",
    "t_arrest",
    "t_wave_over_t_flow",
    "t_bed",
    "t_flow_minus_t_flow_reduced",
)


def chosen_output(name: str, scene: Scene, fidelity: str, transform: str) -> Output | None:
    """The output a single name of :data:`OUTPUT_CHOICES` stands for in a scene; None where the scene has
    none (t_arrest outside arrest scenes, tau_lin in them, t_bed and the difference below fidelity full,
    the difference under log10)."""
    arrest = scene.kind == "arrest"
    if (name == "t_arrest" and not arrest) or (name == "tau_lin" and arrest):
        return None
    if name in ("t_bed", "t_flow_minus_t_flow_reduced") and fidelity != "full":
        return None
    if name == "t_wave":
        return Output.variable(scene.wave_time)
    if name == "t_wave_over_t_flow":
        return Output.ratio(scene.wave_time, "t_flow")
    if name == "bed_change":
        return Output.variable("eroded_depth" if scene.regime == "erosion" else "deposit")
    if name == "t_flow_minus_t_flow_reduced":
        return None if transform == "log10" else Output.difference("t_flow", "t_flow_reduced")
    return Output.variable(name)


def check_outputs(study: Study) -> None:
    """ConfigError unless every name of ``sobol.outputs`` gives some scene an output and every scene gets one."""
    chosen, args = study.sobol.outputs, (study.fidelity, study.sobol.transform)
    for name in chosen:
        if name != "standard" and all(chosen_output(name, sc.scene, *args) is None for sc in study.scenes.values()):
            raise ConfigError(
                f"sobol.outputs: {name!r} is an output of no scene of this study (t_bed and"
                " t_flow_minus_t_flow_reduced need fidelity: full, the latter also transform: none; t_arrest an"
                " arrest scene; tau_lin a scene that keeps flowing)"
            )
    for sc in study.scenes.values():
        if not scene_outputs(sc.scene, *args, chosen):
            raise ConfigError(f"sobol.outputs = {list(chosen)} gives scene {sc.name} no output; add standard")
    target = study.sobol.target
    for name in () if target is None or "all" in target.outputs else target.outputs:
        if all(not target_outputs(study, sc.scene, (name,)) for sc in study.scenes.values()):
            raise ConfigError(
                f"sobol.target.outputs: {name!r} is not an analysed output of any scene of this study"
                f" (sobol.outputs = {list(chosen)})"
            )


def target_outputs(study: Study, scene: Scene, names: tuple[str, ...] | None = None) -> list[Output]:
    """The analysed outputs of a scene that ``sobol.target`` judges (``names``, default the target's):
    every analysed output for ``all``, else those named that the scene analyses."""
    args = (study.fidelity, study.sobol.transform)
    analysed = scene_outputs(scene, *args, study.sobol.outputs)
    names = study.sobol.target.outputs if names is None else names
    if "all" in names:
        return analysed
    return [o for o in scene_outputs(scene, *args, names) if o in analysed]


#: The figures the workflow draws of a scene, in drawing order; ``second_order`` only in studies with second-order indices.
FIGURES = (
    "indices",
    "convergence",
    "second_order",
    "ratio_distribution",
    "worst_ratio",
    "ratio_angle",
    "failure_region",
)


def figure_names(study: Study) -> list[str]:
    """The figures the workflow draws for each scene of ``study``."""
    return [f for f in FIGURES if f != "second_order" or study.second_order]


def scene_variables(scene: Scene, fidelity: str) -> list[str]:
    """The ensemble variables a scene can have at a study fidelity; no other variable is written.

    t_e, A_e and eroded_depth belong to erosion scenes, t_d, A_d and deposit to deposition scenes;
    t_arrest only to arrest scenes (a step or from_rest box never arrests: ``validity_problems``),
    tau_lin only to scenes that keep flowing; t_flow_reduced, t_bed and the full model's evidence
    (n_switch, bed_lags, full_reason) only where the full model can run (fidelity full or adaptive).
    """
    wave = ["t_e", "A_e", "eroded_depth"] if scene.regime == "erosion" else ["t_d", "A_d", "deposit"]
    out = ["q0", "H0", "q_inf", "H_inf", *wave, "t_flow", "t_arrest" if scene.kind == "arrest" else "tau_lin"]
    if fidelity in ("adaptive", "full"):
        out += ["t_flow_reduced", "t_bed", "n_switch", "bed_lags", "full_reason"]
    return [*out, "status", "valid", "fidelity_used"]


def scene_wave_speeds(study: Study, scene: Scene) -> list[str] | None:
    """The wave speeds a scene is evaluated at; None for erosion scenes (the option does not apply)."""
    return None if scene.regime == "erosion" else list(study.wave_speed)


def scene_effects(scene: Scene, study: Study, used=None) -> list[str]:
    """The effects of the fidelities that produced the samples (``used``; default: those the config asks for)."""
    if used is None:
        used = {"reduced", "full"} if study.fidelity == "adaptive" else {study.fidelity}
    speeds = scene_wave_speeds(study, scene) or ["isothermal"]
    return effect_order({e for f in used for w in speeds for e in scene.effects(f, w)})


def per_wave_speed(
    ensemble: xr.Dataset,
    one: Callable[[xr.Dataset, str | None], xr.Dataset],
    joined: Mapping[str, Callable[[list], object]] | None = None,
) -> xr.Dataset:
    """``one(ensemble_1d, wave_speed)`` at each wave speed of a deposition ensemble, concatenated on dim
    ``wave_speed``; ``one(ensemble, None)`` for an ensemble without that dim.

    The result keeps the first part's attributes, but those named in ``joined`` are combined over the
    parts by the function given (``list``, ``" | ".join``), and ``wave_speed`` lists the speeds.
    """
    if "wave_speed" not in ensemble.dims:
        return one(ensemble, None)
    speeds = ensemble["wave_speed"]
    return join_wave_speeds(
        [one(ensemble.sel(wave_speed=w, drop=True), w) for w in speeds.values.tolist()], speeds, joined
    )


def join_wave_speeds(
    parts: list[xr.Dataset], speeds: xr.DataArray | None, joined: Mapping[str, Callable[[list], object]] | None = None
) -> xr.Dataset:
    """The datasets ``parts``, one per wave speed of ``speeds`` (None: one part, returned), as
    :func:`per_wave_speed` joins them."""
    if speeds is None:
        return parts[0]
    import xarray as xr  # here, not at the top: the workflow's parse reads this module without datasets

    ds = xr.concat(parts, dim="wave_speed", data_vars="all", coords="minimal", compat="override", join="override")
    ds = ds.assign_coords(wave_speed=speeds)
    ds.attrs = dict(parts[0].attrs)
    for name, join in (joined or {}).items():
        if name in parts[0].attrs:
            ds.attrs[name] = join([p.attrs[name] for p in parts])
    ds.attrs["wave_speed"] = ", ".join(speeds.values.tolist())
    return ds
