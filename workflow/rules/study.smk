# The study: config -> samples (in shards) -> ensemble -> Sobol' indices and the separation
# check -> figures and the verdict. Each rule's script is one call of granular.pipeline.steps.

# A scene is one job unless the model runs are sharded: every job pays its imports, more than the work
# of a stage at the default N (granular.pipeline.steps).
if STUDY.shards == 1:

    rule scene:
        output:
            **figure_outputs(),
            samples=f"{RESULTS}/{{scene}}/samples.nc",
            ensemble=f"{RESULTS}/{{scene}}/ensemble.nc",
            sobol=f"{RESULTS}/{{scene}}/sobol.nc",
            separation=f"{RESULTS}/{{scene}}/separation.nc",
        log:
            f"{RESULTS}/{{scene}}/logs/scene.log",
        benchmark:
            f"{RESULTS}/{{scene}}/benchmarks/scene.tsv"
        conda:
            "../envs/granular.yaml"
        resources:
            mem_mb=job_mem_mb("scene"),
            runtime=60,
        params:
            figures=list(FIGURES),
            # what of the config this scene's files depend on: a change reruns it (the scripts read snakemake.config)
            depends_on=depends_on("scene"),
        script:
            "../scripts/scene.py"

elif STUDY.sobol.target is not None:
    # A sharded study with a target: each look k (N 2^k) is a design, its shards and a checkpoint that
    # decides; the scene's files come from the last look (granular.pipeline.sequential_steps).

    rule look_sample:
        input:
            before=previous_look("samples.nc"),
        output:
            samples=f"{RESULTS}/{{scene}}/looks/{{look}}/samples.nc",
            todo=f"{RESULTS}/{{scene}}/looks/{{look}}/todo.nc",
        log:
            f"{RESULTS}/{{scene}}/logs/look-{{look}}-sample.log",
        benchmark:
            f"{RESULTS}/{{scene}}/benchmarks/look-{{look}}-sample.tsv"
        conda:
            "../envs/granular.yaml"
        resources:
            mem_mb=1500,
            runtime=10,
        params:
            depends_on=depends_on("sample"),
        script:
            "../scripts/look_sample.py"

    rule look_shard:
        input:
            todo=f"{RESULTS}/{{scene}}/looks/{{look}}/todo.nc",
        output:
            f"{RESULTS}/{{scene}}/looks/{{look}}/shards/{{shard}}.nc",
        log:
            f"{RESULTS}/{{scene}}/logs/look-{{look}}-shard-{{shard}}.log",
        benchmark:
            f"{RESULTS}/{{scene}}/benchmarks/look-{{look}}-shard-{{shard}}.tsv"
        conda:
            "../envs/granular.yaml"
        resources:
            mem_mb=job_mem_mb("shard"),
            runtime=60,
        params:
            depends_on=depends_on("evaluate"),
        script:
            "../scripts/look_shard.py"

    checkpoint look_judge:
        input:
            samples=f"{RESULTS}/{{scene}}/looks/{{look}}/samples.nc",
            todo=f"{RESULTS}/{{scene}}/looks/{{look}}/todo.nc",
            shards=expand(f"{RESULTS}/{{{{scene}}}}/looks/{{{{look}}}}/shards/{{shard}}.nc", shard=SHARDS),
            before_samples=previous_look("samples.nc"),
            before_ensemble=previous_look("ensemble.nc"),
            before_sobol=previous_look("sobol.nc"),
            before_record=previous_look("record.json"),
        output:
            ensemble=f"{RESULTS}/{{scene}}/looks/{{look}}/ensemble.nc",
            sobol=f"{RESULTS}/{{scene}}/looks/{{look}}/sobol.nc",
            record=f"{RESULTS}/{{scene}}/looks/{{look}}/record.json",
        log:
            f"{RESULTS}/{{scene}}/logs/look-{{look}}-judge.log",
        benchmark:
            f"{RESULTS}/{{scene}}/benchmarks/look-{{look}}-judge.tsv"
        conda:
            "../envs/granular.yaml"
        resources:
            mem_mb=job_mem_mb("analyse"),
            runtime=30,
        params:
            depends_on=depends_on("analyse"),
        script:
            "../scripts/look_judge.py"

    rule look_finish:
        input:
            unpack(last_look),
        output:
            **figure_outputs(),
            samples=f"{RESULTS}/{{scene}}/samples.nc",
            ensemble=f"{RESULTS}/{{scene}}/ensemble.nc",
            sobol=f"{RESULTS}/{{scene}}/sobol.nc",
            separation=f"{RESULTS}/{{scene}}/separation.nc",
        log:
            f"{RESULTS}/{{scene}}/logs/look-finish.log",
        benchmark:
            f"{RESULTS}/{{scene}}/benchmarks/look-finish.tsv"
        conda:
            "../envs/granular.yaml"
        resources:
            mem_mb=job_mem_mb("analyse"),
            runtime=60,
        params:
            figures=list(FIGURES),
            depends_on=depends_on("analyse"),
        script:
            "../scripts/look_finish.py"

else:

    # Each shard builds its own rows of the design (design/NNN.nc) and runs the model on them
    # (shards/NNN.nc); gather joins both by copying chunks: no job writes or reads the whole design first.
    rule evaluate_shard:
        output:
            design=kept(f"{RESULTS}/{{scene}}/design/{{shard}}.nc"),
            ensemble=kept(f"{RESULTS}/{{scene}}/shards/{{shard}}.nc"),
        log:
            f"{RESULTS}/{{scene}}/logs/shard-{{shard}}.log",
        benchmark:
            f"{RESULTS}/{{scene}}/benchmarks/shard-{{shard}}.tsv"
        conda:
            "../envs/granular.yaml"
        resources:
            mem_mb=job_mem_mb("shard"),
            runtime=60,
        params:
            depends_on=depends_on("evaluate"),
        script:
            "../scripts/evaluate.py"

    # the shard's partial results (granular.study.sobol_partials, separation_partials), which analyse
    # combines: a job of its own, so a new sobol: or separation: block reruns it and not the model
    rule summarise_shard:
        input:
            design=f"{RESULTS}/{{scene}}/design/{{shard}}.nc",
            ensemble=f"{RESULTS}/{{scene}}/shards/{{shard}}.nc",
        output:
            partials=f"{RESULTS}/{{scene}}/partials/{{shard}}.nc",
            separation_partials=f"{RESULTS}/{{scene}}/separation_partials/{{shard}}.nc",
        log:
            f"{RESULTS}/{{scene}}/logs/summarise-{{shard}}.log",
        benchmark:
            f"{RESULTS}/{{scene}}/benchmarks/summarise-{{shard}}.tsv"
        conda:
            "../envs/granular.yaml"
        resources:
            mem_mb=job_mem_mb("summarise"),
            runtime=10,
        params:
            depends_on=depends_on("analyse"),
        script:
            "../scripts/summarise.py"

    rule gather:
        input:
            design=expand(f"{RESULTS}/{{{{scene}}}}/design/{{shard}}.nc", shard=SHARDS),
            shards=expand(f"{RESULTS}/{{{{scene}}}}/shards/{{shard}}.nc", shard=SHARDS),
        output:
            # keep: partials removes them once analyse has read them (common.smk, kept)
            samples=kept(f"{RESULTS}/{{scene}}/samples.nc"),
            ensemble=kept(f"{RESULTS}/{{scene}}/ensemble.nc"),
        log:
            f"{RESULTS}/{{scene}}/logs/gather.log",
        benchmark:
            f"{RESULTS}/{{scene}}/benchmarks/gather.tsv"
        conda:
            "../envs/granular.yaml"
        resources:
            mem_mb=job_mem_mb("gather"),
            runtime=10,
        params:
            shards=STUDY.shards,
        script:
            "../scripts/gather.py"

    rule analyse:
        input:
            # the whole ensemble only where the partial results do not reduce (sobol.interval: bootstrap)
            **analyse_ensemble(),
            partials=expand(f"{RESULTS}/{{{{scene}}}}/partials/{{shard}}.nc", shard=SHARDS),
            separation_partials=expand(f"{RESULTS}/{{{{scene}}}}/separation_partials/{{shard}}.nc", shard=SHARDS),
        output:
            **figure_outputs(),
            sobol=f"{RESULTS}/{{scene}}/sobol.nc",
            separation=f"{RESULTS}/{{scene}}/separation.nc",
        log:
            f"{RESULTS}/{{scene}}/logs/analyse.log",
        benchmark:
            f"{RESULTS}/{{scene}}/benchmarks/analyse.tsv"
        conda:
            "../envs/granular.yaml"
        resources:
            mem_mb=job_mem_mb("analyse"),
            runtime=60,
        params:
            figures=list(FIGURES),
            depends_on=depends_on("analyse"),
        script:
            "../scripts/analyse.py"


rule verdict:
    input:
        expand(f"{RESULTS}/{{scene}}/separation.nc", scene=SCENES),
    output:
        report(f"{RESULTS}/verdict.txt", caption="../report/verdict.rst", category="Separation of time scales"),
    log:
        f"{RESULTS}/logs/verdict.log",
    benchmark:
        f"{RESULTS}/benchmarks/verdict.tsv"
    conda:
        "../envs/granular.yaml"
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        fail=STUDY.separation.fail,
    script:
        "../scripts/verdict.py"
