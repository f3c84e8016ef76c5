# The paper's figures (Jenkins & Berzi 2016, Figs. 1-4) from the full model with the reduced model
# overlaid: `snakemake -c2 paper` writes results/paper/{steps,timescales,from_rest}.nc and fig*.png.
# Not part of the default target. Optional config block (all keys optional):
#   paper: {parameters: {alpha: 0.4, ...}, t_end: 300, n_out: 1201, wave_speed: isothermal, n: 40}

PAPER_DIR = "results/paper"
PAPER_CONFIG = dict(config.get("paper") or {})
PAPER_CURVES = ("steps", "timescales", "from_rest")
# figure -> the curves it is drawn from
PAPER_FIGURES = {
    "fig1_bed": "steps",
    "fig2_flux": "steps",
    "fig3_timescales": "timescales",
    "fig4_from_rest": "from_rest",
}


rule paper:
    input:
        expand(f"{PAPER_DIR}/{{curves}}.nc", curves=PAPER_CURVES),
        expand(f"{PAPER_DIR}/{{figure}}.png", figure=PAPER_FIGURES),


rule paper_curves:
    output:
        f"{PAPER_DIR}/{{curves}}.nc",
    wildcard_constraints:
        curves="|".join(PAPER_CURVES),
    params:
        kind=lambda wildcards: wildcards.curves,
        parameters=PAPER_CONFIG.get("parameters", {}),
        options={k: v for k, v in PAPER_CONFIG.items() if k != "parameters"},
    log:
        f"{PAPER_DIR}/logs/{{curves}}.log",
    conda:
        "../envs/granular.yaml"
    script:
        "../scripts/paper_curves.py"


rule paper_figure:
    input:
        lambda wildcards: f"{PAPER_DIR}/{PAPER_FIGURES[wildcards.figure]}.nc",
    output:
        f"{PAPER_DIR}/{{figure}}.png",
    wildcard_constraints:
        figure="|".join(PAPER_FIGURES),
    log:
        f"{PAPER_DIR}/logs/{{figure}}.log",
    conda:
        "../envs/granular.yaml"
    script:
        "../scripts/paper_figure.py"
