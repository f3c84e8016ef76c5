"""``python -m granular.accuracy.calibrate``: print the interval calibration table of the docs
(docs/explanation/intervals.md; :func:`granular.accuracy.calibration.calibration_table`; about a minute on 2 cores).

An entry module of its own: the package imports :mod:`.calibration`, so running that module with
``-m`` would execute it a second time (runpy warns).
"""

from __future__ import annotations

import argparse


def main(argv=None) -> list[str]:
    from .calibration import calibration_table

    description = "Print the interval calibration table of docs/explanation/intervals.md (about a minute on 2 cores)."
    argparse.ArgumentParser(prog="python -m granular.accuracy.calibrate", description=description).parse_args(argv)
    rows = calibration_table()
    print("\n".join(rows))
    return rows


if __name__ == "__main__":
    main()
