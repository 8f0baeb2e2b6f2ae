"""The ``segflow`` command: validate, render and run DEM cases.

Examples::

    segflow presets
    segflow validate case.yaml
    segflow render --preset chute-seed000-reduced -o results/dem/chute
    segflow run --preset shear-seed001-reduced -o results/dem/shear --np 2
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from segflow import __version__
from segflow.case import CaseError, case_to_dict, derive, load_case
from segflow.engine import EngineError
from segflow.presets import PRESETS, preset
from segflow.render import RenderError, render_case


def _load(args: argparse.Namespace):
    if (args.case is None) == (args.preset is None):
        raise CaseError("give exactly one of a case file or --preset NAME")
    if args.preset is not None:
        return load_case(preset(args.preset))
    return load_case(args.case)


def _add_case_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("case", nargs="?", help="case description (YAML or JSON)")
    p.add_argument("--preset", choices=sorted(PRESETS), help="use a preset instead of a file")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="segflow", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"segflow {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    sub.add_parser("presets", help="list the case presets")

    p = sub.add_parser("validate", help="validate a case and print its derived quantities")
    _add_case_args(p)

    p = sub.add_parser("render", help="render engine input (script, grains, case.json)")
    _add_case_args(p)
    p.add_argument("-o", "--out", required=True, type=Path, help="output folder")

    p = sub.add_parser("run", help="render and run a case with LAMMPS")
    _add_case_args(p)
    p.add_argument("-o", "--out", required=True, type=Path, help="case folder to create")
    p.add_argument("--np", type=int, default=1, help="MPI ranks (default 1)")
    p.add_argument("--overwrite", action="store_true", help="replace a finished folder")
    p.add_argument("--progress-interval", type=float, default=10.0,
                   help="seconds between progress lines (default 10)")

    args = parser.parse_args(argv)
    try:
        if args.command == "presets":
            for name in sorted(PRESETS):
                print(name)
            return 0
        case = _load(args)
        if args.command == "validate":
            print(json.dumps({"case": case_to_dict(case), "derived": derive(case)}, indent=2))
            return 0
        if args.command == "render":
            paths = render_case(case, args.out)
            print(paths["script"])
            return 0
        if args.command == "run":
            from segflow.run import print_progress, run_case

            folder = run_case(case, args.out, nprocs=args.np, overwrite=args.overwrite,
                              progress=print_progress(),
                              progress_interval=args.progress_interval)
            print(folder)
            return 0
    except (CaseError, RenderError, EngineError, FileExistsError) as err:
        print(f"segflow: error: {err}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
