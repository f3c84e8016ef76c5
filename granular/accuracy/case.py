"""The cases of the accuracy study: one parameter set of one scene, as plain floats, and the output grid."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import flat_ensemble, full
from ..parameters import Parameters
from ..scenes import Scene

SCENES = {
    "erosion": Scene.step(28.0, 29.0),
    "deposition": Scene.step(28.0, 27.0),
    "from_rest": Scene.from_rest(28.85),
}
T_END = 300.0
N_OUT = 601


@dataclass
class Case:
    """One parameter set of one scene, as plain floats, with everything the integrators need.

    ``a`` holds the flat inputs (granular.flat_ensemble.flatten) as floats, ``P`` the full model's
    parameter vector; q0, H0, q_inf, H_inf the closed-form states; t_wave is t_e or t_d.
    """

    name: str
    scene: Scene
    params: Parameters
    wave_speed: str
    a: dict = field(repr=False)
    P: np.ndarray = field(repr=False)
    q0: float = 0.0
    H0: float = 0.0
    q_inf: float = 0.0
    H_inf: float = 0.0
    t_wave: float = 0.0

    @property
    def erosion(self) -> bool:
        return self.scene.regime == "erosion"

    @property
    def dq_target(self) -> float:
        return full.flux_target(self.q0, self.q_inf)

    @property
    def q_target(self) -> float:
        """The flux at which t_flow is reached."""
        return self.q_inf + (self.q0 - self.q_inf) / math.e


def make_case(scene: Scene | str, params: Parameters | None = None, wave_speed: str = "isothermal") -> Case:
    """A :class:`Case` for one parameter set of ``scene`` (a Scene or a key of ``SCENES``)."""
    name = scene if isinstance(scene, str) else scene.label()
    scene = SCENES[scene] if isinstance(scene, str) else scene
    params = Parameters() if params is None else params
    if params.size != 1:
        raise ValueError(f"make_case: needs one parameter set, got shape {params.shape}")
    arr = flat_ensemble.flatten(params, scene)
    cf = flat_ensemble.closed_form(arr, scene, wave_speed)
    a = {k: float(v[0]) for k, v in arr.items()}
    if not float(cf["H_inf"][0]) > 0.0:
        raise ValueError("make_case: the accuracy study needs a flowing final state (tan phi1 > alpha)")
    t_wave = float(cf["t_e"][0] if scene.regime == "erosion" else cf["t_d"][0])
    return Case(
        name,
        scene,
        params,
        wave_speed,
        a,
        full.parameter_matrix(arr, wave_speed)[0].copy(),
        float(cf["q0"][0]),
        float(cf["H0"][0]),
        float(cf["q_inf"][0]),
        float(cf["H_inf"][0]),
        t_wave,
    )


def output_times(t_end: float = T_END, n_out: int = N_OUT) -> np.ndarray:
    """The output grid of q(t) comparisons: ``n_out`` points on [0, t_end]."""
    return np.linspace(0.0, t_end, n_out)
