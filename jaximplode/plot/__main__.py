"""``python -m jaximplode.plot RESULTS.h5 [--out DIR] [--animate]``: a finished run's plots
drawn again from its results file (into its own folder unless ``--out``)."""

from __future__ import annotations

import argparse
import pathlib
import sys

from ..errors import InputError
from . import make_plots, read_output


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m jaximplode.plot", description=__doc__)
    ap.add_argument("results", help="a results.h5 file (or its folder)")
    ap.add_argument("--out", help="folder to write the plots into (default: the file's)")
    ap.add_argument("--animate", action="store_true", help="also write animation.gif")
    a = ap.parse_args(argv)
    path = pathlib.Path(a.results)
    if path.is_dir():
        path = path / "results.h5"
    try:
        if not path.is_file():
            raise InputError("RESULTS.h5", str(path), "an existing results file (or its folder)")
        out, case = read_output(path)
    except (InputError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out.plots = ("sensors", "energy", "fields")
    written = make_plots(out, a.out or path.parent, case=case, animate=a.animate)
    print("wrote " + ", ".join(str(p) for p in written), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
