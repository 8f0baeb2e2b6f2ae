"""The ``segflow`` command: validate, render and run DEM cases.

Examples::

    segflow presets
    segflow validate case.yaml
    segflow render --preset chute-coupled-ngf-reduced -o results/dem/chute
    segflow run --preset shear-bancroft-johnson-2021-reduced -o results/dem/shear --np 2
    segflow run --preset shear-bancroft-johnson-2021-reduced -o results/dem/shear --resume

Exit status: 0 done, 2 refused or failed (one line saying why), 128 + N stopped by signal N
(the engine stopped with it; the folder ``OUT.running`` is left resumable).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import warnings
from pathlib import Path

from segflow import __version__
from segflow.case import CaseError, CaseWarning, case_to_dict, derive, load_case
from segflow.engine import EngineError
from segflow.presets import PRESETS, preset
from segflow.render import RenderError, render_case


def _load(args: argparse.Namespace):
    if (args.case is None) == (args.preset is None):
        raise CaseError("give exactly one of a case file or --preset NAME")
    if args.preset is not None:
        return load_case(preset(args.preset))
    return load_case(args.case)


def _ranks(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= n <= 100_000:
        raise argparse.ArgumentTypeError(f"{n}: must be from 1 to 100000")
    return n


def _seconds(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(x) and 0.01 <= x <= 1e6):
        raise argparse.ArgumentTypeError(f"{text}: must be a number of seconds in [0.01, 1e6]")
    return x


def _folder(text: str) -> Path:
    if not text.strip() or "\x00" in text:
        raise argparse.ArgumentTypeError(f"{text!r} is not a folder path")
    return Path(text)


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
    p.add_argument("-o", "--out", required=True, type=_folder, help="output folder")

    p = sub.add_parser("run", help="render and run a case with LAMMPS")
    _add_case_args(p)
    p.add_argument("-o", "--out", required=True, type=_folder, help="case folder to create")
    p.add_argument("--np", type=_ranks, default=1, help="MPI ranks (default 1)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace a finished case folder (only one that segflow wrote)")
    again = p.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true",
                       help="continue the unfinished run in OUT.running from its newest "
                       "readable checkpoint (refused if that folder holds another case)")
    again.add_argument("--restart-fresh", action="store_true",
                       help="discard an unfinished run in OUT.running and start over")
    p.add_argument("--progress-interval", type=_seconds, default=10.0,
                   help="seconds between progress lines (default 10)")

    args = parser.parse_args(argv)
    try:
        return _dispatch(args)
    except KeyboardInterrupt:  # Ctrl-C outside a run (during validation or rendering)
        print("segflow: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT


def _dispatch(args: argparse.Namespace) -> int:
    from segflow.lock import LockError
    from segflow.safeio import InputError

    try:
        if args.command == "presets":
            for name in sorted(PRESETS):
                print(name)
            return 0
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CaseWarning)
            case = _load(args)
        for w in caught:
            print(f"segflow: warning: {w.message}", file=sys.stderr)
        if args.command == "validate":
            print(json.dumps({"case": case_to_dict(case), "derived": derive(case).to_json()},
                             indent=2))
            return 0
        if args.command == "render":
            paths = render_case(case, args.out)
            print(paths["script"])
            return 0
        if args.command == "run":
            from segflow.run import RunInterrupted, print_progress, run_case

            try:
                folder = run_case(case, args.out, nprocs=args.np, overwrite=args.overwrite,
                                  resume=args.resume, restart_fresh=args.restart_fresh,
                                  progress=print_progress(),
                                  progress_interval=args.progress_interval)
            except RunInterrupted as stop:
                print(f"segflow: {stop}", file=sys.stderr)
                return 128 + stop.signum
            print(folder)
            return 0
    except (CaseError, RenderError, EngineError, FileExistsError, LockError,
            InputError) as err:
        print(f"segflow: error: {err}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
