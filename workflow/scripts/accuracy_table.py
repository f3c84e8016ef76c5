"""Rule accuracy_table: the Markdown tables of results/accuracy/accuracy.md from the study files."""

import json
from pathlib import Path

from granular import accuracy, io


def main(work: dict, reduced: str, ladder: str, sobol: dict, benchmark: str | None, out_md: str) -> None:
    bench = json.loads(Path(benchmark).read_text()) if benchmark else None
    text = accuracy.markdown_summary(
        {k: io.read_netcdf(v) for k, v in work.items()},
        io.read_netcdf(reduced),
        io.read_netcdf(ladder),
        {k: io.read_netcdf(v) for k, v in sobol.items()},
        bench,
    )
    tmp = Path(out_md).with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(out_md)


if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    inp = sm.input
    work = {Path(p).stem.removeprefix("work_precision_"): p for p in inp.work}
    sobol = {Path(p).stem.removeprefix("sobol_cost_"): p for p in inp.sobol}
    with open(sm.log[0], "w") as f:
        main(work, inp.reduced, inp.ladder, sobol, inp.benchmark, sm.output[0])
        print(f"accuracy tables -> {sm.output[0]}", file=f)
