"""The study's figures: the paper's notation in every label, the threshold in every panel that shows the
ratio, small and below-noise indices visible at their value, no degenerate figure for a scene whose slope is
fixed, S2 as a readable heat map, every configured file format, and each figure a drawn PNG."""

import re

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from granular import io, plotting, study
from granular.plotting import notation  # noqa: E402
from granular.plotting import style as figure_style

# The paper's symbols, written here as the paper prints them (not read from granular.plotting).
PAPER = {"c_hat": r"$\hat c$", "xi": r"$\xi$", "S": r"$S$", "Z": r"$Z$", "e": r"$e$", "phi1": r"$\phi_1$"}
CODE_NAMES = re.compile(r"c_hat|_over_|t_flow|tau_lin|phi[01]|(?<!\\)\bxi\b|\[deg|degree")


@pytest.fixture(scope="module")
def chain(tiny_config):
    cfg = study.resolve_config(tiny_config(N=32, shards=1, fidelity="reduced", second_order=True))
    samples = study.sample(cfg)
    ens = study.gather([study.evaluate(cfg, "deposition", samples)], samples.sizes["sample"])
    return samples, study.sobol_indices(cfg, "deposition", ens), study.separation(cfg, "deposition", samples, ens)


@pytest.fixture(scope="module")
def ease(tiny_config):
    """A scene whose final slope is uncertain and whose ratio crosses the threshold (deposition to 22°)."""
    cfg = study.resolve_config(tiny_config(N=32, shards=1, fidelity="reduced"))
    samples = study.sample(cfg, "ease")
    ens = study.gather([study.evaluate(cfg, "ease", samples)], samples.sizes["sample"])
    return samples, study.sobol_indices(cfg, "ease", ens), study.separation(cfg, "ease", samples, ens)


def every_figure(chain, ease):
    (_, sobol, sep), (_, e_sobol, e_sep) = chain, ease
    return {
        "indices": plotting.sobol_indices(sobol),
        "convergence": plotting.convergence(sobol),
        "second_order": plotting.second_order(sobol),
        "ratio_distribution": plotting.ratio_distribution(sep),
        "worst_ratio": plotting.worst_ratio(sep),
        "ratio_angle_fixed": plotting.ratio_against_angle(sep),
        "ratio_angle": plotting.ratio_against_angle(e_sep),
        "indices_ease": plotting.sobol_indices(e_sobol),
        "worst_ratio_ease": plotting.worst_ratio(e_sep),
    }


def texts(fig):
    """Every string a reader sees on the figure: titles, axis and tick labels, texts, legends."""
    out = [fig.get_suptitle(), *(t.get_text() for t in fig.texts)]
    for leg in fig.legends:
        out += [t.get_text() for t in leg.get_texts()]
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        out += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel(), *(t.get_text() for t in ax.texts)]
        out += [t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels()]
        if ax.get_legend():
            out += [t.get_text() for t in ax.get_legend().get_texts()]
    return [t for t in out if t]


def ratio_axes(fig):
    return [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]


def test_no_code_name_in_any_figure_and_the_papers_symbols_in_each(chain, ease):
    figs = every_figure(chain, ease)
    for name, fig in figs.items():
        bad = [t for t in texts(fig) if CODE_NAMES.search(t)]
        assert bad == [], f"{name}: code names in {bad}"
    ticks = [t.get_text() for t in figs["indices_ease"].axes[0].get_xticklabels()]
    assert ticks == [PAPER[p] for p in ("c_hat", "xi", "S", "Z", "e", "phi1")] + ["dummy"]
    assert figs["ratio_distribution"].axes[0].get_xlabel() == r"$t_d/t_\mathrm{flow}$"
    assert figs["worst_ratio"].axes[0].get_ylabel().startswith(r"$t_d/t_\mathrm{flow}$")
    assert figs["ratio_angle"].axes[0].get_xlabel() == r"$\phi_1$ [°]"  # one angle unit, the degree sign
    assert any(r"$S$ [" in ax.get_xlabel() for ax in figs["worst_ratio"].axes)
    assert {t.get_text() for t in figs["convergence"].legends[0].get_texts()} >= {PAPER["c_hat"], "dummy"}


def test_label_builds_ratios_differences_and_transforms_from_the_symbols():
    assert notation.label("t_e_over_t_flow") == r"$t_e/t_\mathrm{flow}$"
    assert notation.label("t_flow_minus_t_flow_reduced") == r"$t_\mathrm{flow} - t_\mathrm{flow}^\mathrm{reduced}$"
    assert notation.label("log10_t_d_over_t_flow") == r"$\log_{10}\,(t_d/t_\mathrm{flow})$"
    assert notation.label("dummy") == "dummy" and notation.label("c_hat") == PAPER["c_hat"]


def threshold_marks(ax):
    return [a for a in ax.get_children() if a.get_gid() == "threshold"]


def test_every_panel_showing_the_ratio_marks_the_threshold(chain, ease):
    figs = every_figure(chain, ease)
    thr = float(ease[2]["threshold"].values.ravel()[0])
    for name in ("ratio_distribution", "worst_ratio", "ratio_angle_fixed", "ratio_angle", "worst_ratio_ease"):
        for ax in ratio_axes(figs[name]):
            assert threshold_marks(ax), f"{name}: a panel without the threshold"
    # where the ratios reach the threshold it is a line at its value in each panel, inside the axis
    for name in ("ratio_angle", "worst_ratio_ease"):
        for ax in ratio_axes(figs[name]):
            (line,) = threshold_marks(ax)
            assert isinstance(line, Line2D) and np.allclose(line.get_ydata(), thr)
            lo, hi = ax.get_ylim()
            assert lo < thr < hi


def test_indices_below_the_noise_floor_are_drawn_at_their_value_and_visible(chain):
    _, sobol, _ = chain
    fig = plotting.sobol_indices(sobol)
    outputs = sobol["output"].values.tolist()
    n_open = n_below = 0
    for ax, out in zip(fig.axes, outputs, strict=False):
        lo, hi = ax.get_ylim()
        open_marks = [ln for ln in ax.get_lines() if ln.get_markerfacecolor() in ("white", "w", (1, 1, 1, 1))]
        ys = np.concatenate([ln.get_ydata() for ln in open_marks]) if open_marks else np.array([])
        n_open += ys.size
        assert np.all((ys >= lo) & (ys <= hi))  # on the axis, never below it
        for k in ("S1", "ST"):
            below = ~sobol[f"{k}_above_noise"].sel(output=out).values.astype(bool)
            vals = sobol[k].sel(output=out).values[below]
            n_below += below.sum()
            # an index large enough for the axis is drawn at its own value, at a height one can see
            for v in vals[vals > lo]:
                assert np.isclose(ys, v).any()
                px = ax.transData.transform([(0, v)])[0, 1] - ax.transData.transform([(0, lo)])[0, 1]
                assert v < 3 * lo or px > 5
    assert n_below > 0 and n_open == n_below
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels[:2] == ["S1 (first order)", "ST (total)"] and "not distinguishable from zero" in labels[2]
    handle = fig.legends[0].legend_handles[2]
    assert handle.get_markerfacecolor() == "white"  # the legend's open marker is the figure's


def test_a_fixed_slope_scene_gets_the_ratio_against_the_threshold_not_a_strip(chain, ease):
    _, _, sep = chain
    assert np.ptp(sep["phi1"].values) == 0 and np.ptp(sep["phi0"].values) == 0
    fig = plotting.ratio_against_angle(sep)
    (ax,) = ratio_axes(fig)
    (cloud,) = ax.collections
    x_px = ax.transData.transform(cloud.get_offsets())[:, 0]
    left, right = ax.transAxes.transform([(0, 0), (1, 0)])[:, 0]
    assert np.ptp(x_px) > 0.1 * (right - left)  # the samples spread across the axis
    thr = float(sep["threshold"].values.ravel()[0])
    r = sep["ratio"].values[sep["valid"].values.astype(bool)]
    lo, hi = ax.get_xlim()
    assert lo <= r.min() and hi >= r.max()
    assert threshold_marks(ax)
    margin = f"{thr / r.max():.3g}× below the threshold"
    assert any(margin in t.get_text() for t in ax.texts)
    # a scene whose slope varies still gets the ratio against it
    assert ratio_axes(plotting.ratio_against_angle(ease[2]))[0].get_xlabel().startswith(PAPER["phi1"])


def test_ratio_axis_is_zoomed_to_the_data(chain):
    _, _, sep = chain
    ax = plotting.ratio_distribution(sep).axes[0]
    r = sep["ratio"].values[sep["valid"].values.astype(bool)]
    lo, hi = ax.get_xlim()
    assert lo <= r.min() and hi >= r.max()
    # the threshold (0.01) lies a decade above the deposition ratios: the axis stays on the data
    assert np.log10(hi / lo) < np.log10(r.max() / r.min()) + 1.0 and hi < 0.01
    (mark,) = threshold_marks(ax)
    assert "threshold 0.01" in mark.get_label() and "decades above" in mark.get_label()


def test_second_order_heatmap_writes_each_pair_and_greys_those_below_noise(chain):
    _, sobol, _ = chain
    fig = plotting.second_order(sobol)
    D, n_out = sobol.sizes["parameter"], sobol.sizes["output"]
    panels = [ax for ax in fig.axes if ax.images]
    assert len(panels) == n_out
    assert sum(len(ax.texts) for ax in panels) == n_out * D * (D - 1) // 2
    first = sobol.isel(wave_speed=0, output=0)
    rgba = np.asarray(panels[0].images[0].get_array())
    below = ~first["S2_above_noise"].values.astype(bool) & np.isfinite(first["S2"].values)
    # the triangle only: rows the first D - 1 inputs, columns the last D - 1
    assert rgba.shape[:2] == (D - 1, D - 1) and below[-1].sum() == below[:, 0].sum() == 0
    assert below.any() and np.allclose(rgba[below[:-1, 1:]][:, :3], 0.88)
    assert [t.get_text() for t in panels[0].get_yticklabels()][:2] == [PAPER["c_hat"], PAPER["xi"]]


def test_every_figure_is_a_drawn_png_of_its_size(chain, ease, tmp_path, drawn_png):
    for name, fig in every_figure(chain, ease).items():
        size = tuple(round(v) for v in fig.get_size_inches() * 130)
        drawn_png(io.write_figure(fig, tmp_path / f"{name}.png", dpi=130), size=size)


@pytest.mark.parametrize(("fmt", "magic"), [("png", b"\x89PNG"), ("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_every_format_is_written(chain, tmp_path, fmt, magic):
    _, sobol, _ = chain
    path = io.write_figure(plotting.convergence(sobol), tmp_path / f"convergence.{fmt}")
    assert path.read_bytes().startswith(magic)


def test_the_figures_write_png_at_a_low_zlib_level(chain, tmp_path, monkeypatch):
    from PIL import Image

    _, sobol, _ = chain
    saved = []
    monkeypatch.setattr(Image.Image, "save", lambda self, fp, format=None, **kw: saved.append((format, kw)))
    io.write_figure(plotting.convergence(sobol), tmp_path / "c.png")
    assert [kw.get("compress_level") for fmt, kw in saved if fmt.lower() == "png"] == [3]


def test_the_figure_benchmark_draws_a_scene_in_a_fresh_process_with_the_checkout_it_names(chain, tmp_path):
    from pathlib import Path

    from benchmarks import figures as bench

    samples, sobol, sep = chain
    scene = tmp_path / "deposition"
    scene.mkdir()
    for name, ds in (("samples", samples), ("sobol", sobol), ("separation", sep)):
        io.write_netcdf(ds, scene / f"{name}.nc")
    names = bench.figure_names(scene)
    assert names == list(bench.FIGURES)  # the chain has S2: second_order is drawn too
    root = Path(plotting.__file__).resolve().parents[2]
    res = bench.run_once(root, scene, tmp_path / "out")
    assert all(res[k] > 0 for k in ("import", "read", "figures", *names))
    assert np.isclose(sum(res[n] for n in names), res["figures"])  # each figure's share adds up
    assert sorted(p.stem for p in (tmp_path / "out").glob("*.png")) == sorted(names)
    with pytest.raises(SystemExit, match="no granular/plotting there"):
        bench.main(["--old", str(tmp_path), str(scene)])


def test_drawing_freezes_the_objects_alive_before_it_and_still_collects_its_own_garbage():
    import gc
    import weakref

    class Node:
        pass

    assert gc.get_freeze_count() == 0
    with figure_style.young_garbage_only():
        assert gc.get_freeze_count() > 0  # the heap the job had: the collector's passes skip it
        a, b = Node(), Node()
        a.other, b.other = b, a  # a cycle, as a Figure and its Axes
        gone = weakref.ref(a)
        del a, b
        gc.collect()
        assert gone() is None
    assert gc.get_freeze_count() == 0
    gc.freeze()
    try:
        with figure_style.young_garbage_only():
            pass
        assert gc.get_freeze_count() > 0  # a caller's own freeze is left as it was
    finally:
        gc.unfreeze()


def _drawn(fig):
    """``fig`` drawn on an Agg canvas, and its renderer (for the extents of what it drew)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _s2_cell(fig, output, row, col):
    """The text written in the heat map of ``output`` at (row, col) of its triangle."""
    (ax,) = [ax for ax in fig.axes if ax.images and ax.get_title().startswith(notation.label(output))]
    (text,) = [t for t in ax.texts if np.allclose(t.get_position(), (col, row))]
    return text


def test_a_small_pair_distinguishable_from_zero_keeps_its_digits(chain):
    """c_hat x e on t_flow, 0.0034 +- 0.0005 (issue 27): distinguishable from zero, so not "0.00"."""
    _, sobol, _ = chain
    s2 = sobol.copy(deep=True)
    at = dict(wave_speed=s2["wave_speed"].values[0], output="t_flow", parameter="c_hat", parameter_2="e")
    s2["S2"].loc[at], s2["S2_conf"].loc[at], s2["S2_above_noise"].loc[at] = 0.0034, 0.0005, True
    col = s2["parameter"].values.tolist().index("e") - 1  # columns: the last D - 1 inputs
    fig = plotting.second_order(s2)
    assert _s2_cell(fig, "t_flow", 0, col).get_text() == "0.0034"
    # a pair not distinguishable from zero stays at two decimals, grey
    s2["S2_above_noise"].loc[at] = False
    grey = _s2_cell(plotting.second_order(s2), "t_flow", 0, col)
    assert grey.get_text() == "0.00" and grey.get_color() == "0.45"
    assert plotting.indices._s2_text(-2.5e-4, True) == "-2.5×10⁻⁴" and plotting.indices._s2_text(0.2, True) == "0.20"


def test_every_figures_title_legend_and_footer_lie_inside_it(chain, ease):
    """The deposition scene's second-order title ran past both edges at report size (issue 27)."""
    long = "step 28 -> 27 deg (deposition over a bed of glass beads, as in the experiments of Fig. 3)"
    figs = {
        **every_figure(chain, ease),
        "second_order_deposition": plotting.second_order(chain[1]),
        "long_scene_name": plotting.ratio_distribution(chain[2].assign_attrs(scene=long)),
    }
    for name, fig in figs.items():
        renderer = _drawn(fig)
        box = fig.bbox
        for artist in [*fig.texts, *fig.legends]:
            ext = artist.get_window_extent(renderer)
            inside = ext.x0 >= box.x0 and ext.x1 <= box.x1 and ext.y0 >= box.y0 and ext.y1 <= box.y1
            assert inside, f"{name}: {getattr(artist, 'get_text', lambda: 'legend')()!r} at {ext} outside {box}"


def test_convergence_draws_small_indices_on_a_log_axis_apart_from_zero(chain):
    _, sobol, _ = chain
    fig = plotting.convergence(sobol)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert panels and all(ax.get_yscale() == "log" for ax in panels)
    st = sobol["ST_convergence"].isel(wave_speed=0)
    smallest = []
    for ax, out in zip(panels, sobol["output"].values.tolist(), strict=True):
        last = st.sel(output=out).isel(n_base=-1).values
        small = last[last > 1e-3].min()  # e's ST, 0.006 on t_flow: on a linear axis to 1, one pixel off zero
        smallest.append(small)
        (dots,) = ax.collections[-1:]
        ys = dots.get_offsets()[:, 1]
        assert np.isclose(ys, small).any()
        lo, hi = (ax.transData.transform([(1, v)])[0, 1] for v in ax.get_ylim())
        height = ax.transData.transform([(1, small)])[0, 1] - lo
        assert height > 0.1 * (hi - lo), f"{out}: ST {small:.3g} drawn {height:.0f} px above the axis"
    assert min(smallest) < 0.01


def _marks_at_floor(ax):
    """{x: marker} of the marks drawn on the bottom of the axis."""
    lo = ax.get_ylim()[0]
    return {round(float(x), 2): ln.get_marker() for ln in ax.get_lines() for x, y in zip(*ln.get_data(), strict=True)
            if np.isclose(y, lo)}  # fmt: skip


def test_indices_tell_a_structural_zero_from_an_index_below_the_axis(chain):
    """The dummy's index and those of inputs an output does not depend on are zero to round-off: a
    cross; a real but small (or negative) index below the axis: a triangle (issue 27)."""
    _, sobol, _ = chain
    ds = sobol.copy(deep=True)
    one = ds.isel(wave_speed=0).sel(output="t_d")
    zero = (np.abs(one["S1"]) + one["S1_conf"] <= one["roundoff_floor_S1"]).values
    params = ds["parameter"].values.tolist()
    assert zero[params.index("dummy")] and zero.sum() >= 2  # the dummy and an input t_d does not depend on
    real = next(i for i, p in enumerate(params) if zero[i] and p != "dummy")
    at = dict(wave_speed=ds["wave_speed"].values[0], output="t_d", parameter=params[real])
    ds["S1"].loc[at], ds["S1_conf"].loc[at] = -1e-3, 2e-3  # not zero to round-off: a negative estimate
    fig = plotting.sobol_indices(ds)
    marks = _marks_at_floor(fig.axes[0])
    x = np.arange(len(params)) - 0.17  # S1's column
    assert marks[round(x[params.index("dummy")], 2)] == "x"
    assert marks[round(x[real], 2)] == "v"
    assert {marks[round(x[i], 2)] for i in np.flatnonzero(zero) if i != real} == {"x"}
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(t.startswith("zero to round-off") for t in labels) and any(t.startswith("below 10") for t in labels)


def _target_run(sobol, reason):
    """``sobol`` as a run to a half-width of 0.01 that doubled N from 8 to 32 writes it (``reason``)."""
    looks = {"look_halfwidth": ("look", np.array([0.2, 0.1, 0.05]), {"long_name": "half-width", "units": "1"})}
    attrs = dict(target_halfwidth=0.01, target_N_max=32, target_wall_seconds="none", N_start=8, N_reached=32,
                 stop_reason=reason)  # fmt: skip
    return sobol.assign(looks).assign_attrs(attrs)


def _footer(fig):
    return next(t.get_text() for t in fig.texts if "granular" in t.get_text())


def test_the_footer_of_a_run_to_a_target_says_the_target_and_how_it_ended(chain, tmp_path, monkeypatch):
    """Every figure of the scene, as steps._figures draws them from the files (issue 27: the footers said
    only "N = 4096")."""
    from granular.pipeline import steps
    from granular.study.outputs import FIGURES

    samples, sobol, sep = chain
    for name, ds in (("samples", samples), ("sobol", _target_run(sobol, "N_max")), ("separation", sep)):
        io.write_netcdf(ds, tmp_path / f"{name}.nc")
    figs = {}
    monkeypatch.setattr(io, "write_figure", lambda fig, path: figs.setdefault(path, fig))
    names = list(FIGURES)
    files = steps.SceneFiles(*(str(tmp_path / f"{n}.nc") for n in ("samples", "ensemble", "sobol", "separation")),
                             figures={n: n for n in names})  # fmt: skip
    steps._figures(files, lambda line: None)
    assert sorted(figs) == sorted(names)
    for name, fig in figs.items():
        design, target = _footer(fig).split("\n")
        assert "N = 32 base rows" in design, name
        assert target == (
            "target half-width 0.01 NOT met: N = 8 doubled to 32, stopped by the budget N_max = 32, largest judged 0.05"
        ), name
        renderer = _drawn(fig)
        top = next(t for t in fig.texts if "granular" in t.get_text()).get_window_extent(renderer).y1
        assert all(leg.get_window_extent(renderer).y0 >= top for leg in fig.legends), f"{name}: legend on the footer"
    met = _footer(plotting.sobol_indices(_target_run(sobol, "target")))
    assert met.endswith("target half-width 0.01 met (N = 8 doubled to 32, largest judged 0.05)")
    assert "\n" not in _footer(plotting.sobol_indices(sobol))  # a fixed N: the design only


def test_the_drawn_check_refuses_a_blank_png_one_of_few_colours_and_one_barely_drawn(tmp_path, drawn_png):
    import matplotlib.image

    rng = np.random.default_rng(1)
    barely = np.ones((100, 100, 3))
    barely[0, :20] = rng.random((20, 3))  # 20 colours on 0.2 % of the pixels
    cases = {
        "white": np.ones((40, 60, 3)),
        "two_colours": np.repeat([[[1.0, 1.0, 1.0]], [[0.0, 0.0, 0.0]]], 20, axis=0).repeat(60, axis=1),
        "barely": barely,
        "noise": rng.random((40, 60, 3)),
    }
    for name, pixels in cases.items():
        matplotlib.image.imsave(tmp_path / f"{name}.png", pixels)
    drawn_png(tmp_path / "noise.png", size=(60, 40))
    for name, why in [
        ("white", "0.00% drawn, 1 colours"),
        ("two_colours", "50.00% drawn, 2 colours"),
        ("barely", "0.20% drawn"),
    ]:
        with pytest.raises(AssertionError, match=rf": blank \({why}"):
            drawn_png(tmp_path / f"{name}.png")
    with pytest.raises(AssertionError, match="60 x 40 px, not"):
        drawn_png(tmp_path / "noise.png", size=(40, 60))
