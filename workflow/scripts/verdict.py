"""Rule verdict: print the one-line verdict of every scene; fail if asked to and the claim fails somewhere."""

from pathlib import Path

from granular import io, study


def main(separation_paths: list[str], out_path: str, fail: bool, log=print) -> bool:
    lines, holds = [], True
    for path in separation_paths:
        ds = io.read_netcdf(path)
        lines.append(study.verdict(ds))
        holds &= study.claim_holds(ds)
    summary = f"separation claim {'holds in every scene' if holds else 'FAILS in some scene'}"
    for line in [*lines, summary]:
        log(line)
    if fail and not holds:
        raise SystemExit(f"{summary} and separation.fail is true; see {', '.join(separation_paths)}")
    tmp = Path(out_path).with_suffix(".tmp")
    tmp.write_text("\n".join([*lines, summary]) + "\n")
    tmp.replace(out_path)
    return holds


if "snakemake" in globals():
    sm = snakemake  # noqa: F821
    with open(sm.log[0], "w") as f:

        def log(line):
            print(line, file=f, flush=True)
            print(line, flush=True)

        main(list(sm.input), sm.output[0], sm.params.fail, log=log)
