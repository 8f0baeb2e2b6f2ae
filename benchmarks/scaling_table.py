"""The 1-vs-2-rank table of docs/performance.md from measured runs (data/scaling_runs.csv).

Run:  .venv/bin/python benchmarks/scaling_table.py [--csv benchmarks/data/scaling_runs.csv]

The rows come from ``bench_cost.py --out benchmarks/data/scaling_runs.csv --sizes 1500,4000
--pair-styles granular --ranks 1,2`` run with nothing else on the machine (each row records its
load average): the same settled state of each cell on 1 and on 2 ranks, 2,000 production steps.
For each cell and size the table gives the wall time per step on 1 and on 2 ranks, the speed-up
(their ratio) and the parallel efficiency (speed-up / 2), and the CPU seconds per step that the
two ranks spent together against the one rank's (the halo exchange and the work split's cost).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

DEFAULT = Path(__file__).with_name("data") / "scaling_runs.csv"


def rows(path: Path) -> dict[tuple[str, int], dict[int, dict[str, str]]]:
    """(cell, grains) -> ranks -> the measured row (the last one where a run was repeated)."""
    out: dict[tuple[str, int], dict[int, dict[str, str]]] = {}
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            out.setdefault((r["cell"], int(r["grains"])), {})[int(r["ranks"])] = r
    return out


def table(path: Path) -> str:
    """The Markdown table (one line per cell and size with both rank counts measured)."""
    lines = ["| cell | grains | wall ms/step, 1 rank | wall ms/step, 2 ranks | speed-up | "
             "efficiency | CPU, 2 ranks / 1 rank | load (1 min) | date |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (cell, grains), by_rank in sorted(rows(path).items()):
        if not {1, 2} <= set(by_rank):
            continue
        one, two = by_rank[1], by_rank[2]
        w1 = float(one["wall_s"]) / int(one["steps"]) * 1e3
        w2 = float(two["wall_s"]) / int(two["steps"]) * 1e3
        c = float(two["cpu_s_per_step"]) / float(one["cpu_s_per_step"])
        load = max(float(one["load1"]), float(two["load1"]))
        lines.append(f"| {cell} | {grains:,} | {w1:.3f} | {w2:.3f} | {w1 / w2:.2f}x | "
                     f"{w1 / w2 / 2:.0%} | {c:.2f} | ≤ {load:.1f} | {one['date'][:10]} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", type=Path, default=DEFAULT)
    print(table(ap.parse_args().csv))


if __name__ == "__main__":
    main()
