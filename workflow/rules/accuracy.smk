# What accuracy costs: `snakemake -c2 accuracy` writes results/accuracy/ (netCDF, PNG,
# accuracy.md, benchmark.json). Not part of the default target. Each rule's script is one call of
# granular.accuracy.steps. The benchmark declares two threads, a fixed number (not workflow.cores,
# which is unset under --report, --lint and cluster executors): with -c2 on the two-core machine it
# measures on, nothing else runs beside it. The other studies are single-threaded.
#
# The box of the studies is the default study's: the scripts read it from the resolved config
# (granular.study.parameter_box(config)); the rules name it in their params so that a change of it
# reruns them. The benchmark always uses the box of config/config.yaml (granular.accuracy.default_box).
ACC = "results/accuracy"
ACC_SCENES = ["erosion", "deposition", "from_rest"]
ACC_SOBOL_SCENES = ["erosion", "deposition"]
ACC_CAP = 2.0  # CPU-time cap per scipy run in the work-precision study, seconds


rule accuracy:
    input:
        expand(f"{ACC}/work_precision_{{s}}.nc", s=ACC_SCENES),
        expand(f"{ACC}/figures/work_precision_{{s}}.png", s=ACC_SCENES),
        f"{ACC}/reduced_resolution.nc",
        f"{ACC}/fidelity_ladder.nc",
        expand(f"{ACC}/sobol_cost_{{s}}.nc", s=ACC_SOBOL_SCENES),
        f"{ACC}/accuracy.md",
        f"{ACC}/benchmark.json",


rule accuracy_work_precision:
    output:
        nc=f"{ACC}/work_precision_{{wp_scene}}.nc",
        png=f"{ACC}/figures/work_precision_{{wp_scene}}.png",
    log:
        f"{ACC}/logs/work_precision_{{wp_scene}}.log",
    wildcard_constraints:
        wp_scene="erosion|deposition|from_rest",
    conda:
        "../envs/granular.yaml"
    threads: 1
    params:
        cap=ACC_CAP,
    script:
        "../scripts/accuracy_work_precision.py"


rule accuracy_reduced:
    output:
        nc=f"{ACC}/reduced_resolution.nc",
        png=f"{ACC}/figures/reduced_resolution.png",
    log:
        f"{ACC}/logs/reduced_resolution.log",
    conda:
        "../envs/granular.yaml"
    threads: 1
    params:
        box=config["parameters"],  # the study's box, read from the config (a change reruns the job)
        n=4096,
    script:
        "../scripts/accuracy_reduced.py"


rule accuracy_ladder:
    output:
        nc=f"{ACC}/fidelity_ladder.nc",
        png=f"{ACC}/figures/fidelity_ladder.png",
    log:
        f"{ACC}/logs/fidelity_ladder.log",
    conda:
        "../envs/granular.yaml"
    threads: 1
    params:
        box=config["parameters"],
        n=1024,
    script:
        "../scripts/accuracy_ladder.py"


# The Sobol' estimation cost: the real error of the indices against an independent design
# of 2^reference_exponent base rows and the reported half-width, over n_seeds independent estimates
# at each N, for SALib's bootstrap and for R = 2, 4, 8, 16 replicates (granular.accuracy.cost_ladder).
# About 2.5 min of CPU per scene.
rule accuracy_sobol:
    output:
        nc=f"{ACC}/sobol_cost_{{wp_scene}}.nc",
        png=f"{ACC}/figures/sobol_cost_{{wp_scene}}.png",
    log:
        f"{ACC}/logs/sobol_cost_{{wp_scene}}.log",
    wildcard_constraints:
        wp_scene="erosion|deposition",
    conda:
        "../envs/granular.yaml"
    threads: 1
    params:
        box=config["parameters"],
        sobol=config["sobol"],
        seed=config["seed"],
        exponents=list(range(8, 15)),  # N = 2^8 .. 2^14
        n_seeds=20,  # independent estimates per method and N
        reference_exponent=18,  # the reference: one design of 2^18 base rows
    script:
        "../scripts/accuracy_sobol.py"


# The benchmark's in-process measurements (granular.accuracy.benchmark). The whole study's wall time
# (default_study_s) is not measured here, since a rule does not run the workflow it is part of: the file
# says so, and `python -m granular.accuracy --with-study` measures it from the command line.
rule accuracy_benchmark:
    output:
        f"{ACC}/benchmark.json",
    log:
        f"{ACC}/logs/benchmark.log",
    conda:
        "../envs/granular.yaml"
    threads: 2
    params:
        cap=3.0,  # CPU-time cap per scipy run, seconds (the benchmark's own default)
    script:
        "../scripts/accuracy_benchmark.py"


rule accuracy_table:
    input:
        work=expand(f"{ACC}/work_precision_{{s}}.nc", s=ACC_SCENES),
        reduced=f"{ACC}/reduced_resolution.nc",
        ladder=f"{ACC}/fidelity_ladder.nc",
        sobol=expand(f"{ACC}/sobol_cost_{{s}}.nc", s=ACC_SOBOL_SCENES),
        benchmark=f"{ACC}/benchmark.json",
    output:
        f"{ACC}/accuracy.md",
    log:
        f"{ACC}/logs/accuracy_table.log",
    conda:
        "../envs/granular.yaml"
    threads: 1
    script:
        "../scripts/accuracy_table.py"
