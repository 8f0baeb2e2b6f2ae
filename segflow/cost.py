"""What a DEM run costs before it starts: grains, steps, atom-steps, core-hours, dump volume.

``segflow validate`` and the campaign's dry run print :func:`estimate` for each case; above
:data:`CONFIRM_CORE_HOURS` core-hours or :data:`CONFIRM_DUMP_GB` GB of dumps (``segflow run``
and ``render`` take ``--max-core-hours`` / ``--max-dump-gb``; the campaign has config keys
``confirm.core_hours`` / ``confirm.dump_gb``) a run needs ``--yes`` (or a typed ``yes`` at a
terminal).

The core-hours are an *estimate within a factor* :data:`COST_FACTOR` either way, not a bound.
The CPU time of one step on ``P`` ranks, summed over the ranks, is modelled per cell kind,
dimension and pair style as

    t_step = P * a + b * grains                                   [CPU s per step]

with ``a`` the fixed cost of a step on one rank (fixes, neighbour-list bookkeeping, thermo and
watchdog computes) and ``b`` the cost per flowing grain, wall and base grains included (the
annular cell's wall grains grow with its surface, not with ``grains``, and go into ``b``).
:data:`STEP_COST` holds ``(a, b)``, fitted by :func:`fit_step_cost` (least squares in the
relative error) to the one-rank rows of ``benchmarks/data/cost_runs.csv``: short real runs of
every cell at about 600, 1,500 and 4,000 grains in the production stage after the preset's
own settling, measured by ``benchmarks/bench_cost.py`` as LAMMPS's loop time x ranks x its
"% CPU use" (CPU seconds, so that the load of the shared machine they ran on matters less; the
load average is recorded with each row). ``tests/test_cost.py`` fits the model to part of
those rows and checks that it predicts every held-out row (the middle sizes, the Hertz chute,
the 2-rank runs whose ranks kept their cores) within :data:`COST_FACTOR`, and that the
constant-throughput model fails the same check. What the factor does not cover: a paper run's
state (denser or more dilute flow than the short measured stage has more or fewer contacts per
grain), sizes far above the largest measured (4,000 grains), the halo of many ranks
(:func:`ghost_fraction`) and another machine's speed; the data are from one 2-core machine.

A pair style not in the table takes ``granular``'s cost (the slower one); a cell kind not in
the table takes the largest per-grain cost of its pair style.

The dump volume is frames x flowing grains x bytes per grain and frame (particles + contacts
dumps), measured per cell by ``benchmarks/bench_scaling.py`` on its runs (split-bottom cells
take the annular figure: the same wall columns).

:func:`ghost_fraction` and :func:`max_useful_ranks` are the halo model of a domain
decomposition (``docs/performance.md``): how many ghost grains a rank holds per grain it owns,
and the rank count beyond which that exceeds a limit.
"""

from __future__ import annotations

import csv
import math
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from segflow.case import derive
from segflow.cells.base import max_diameter

#: (cell kind, dimension, pair style) -> (a [CPU s per step and rank], b [CPU s per step and
#: grain]): t_step = ranks * a + b * grains; fitted by fit_step_cost to the one-rank rows of
#: benchmarks/data/cost_runs.csv (regenerate: python -m segflow.cost benchmarks/data/cost_runs.csv)
STEP_COST: dict[tuple[str, int, str], tuple[float, float]] = {
    ('annular', 3, 'gran/hooke/history'): (3.328e-05, 2.933e-07),
    ('annular', 3, 'granular'): (4.64e-05, 4.055e-07),
    ('chute', 2, 'gran/hooke/history'): (0, 8.497e-08),
    ('chute', 2, 'granular'): (0, 1.78e-07),
    ('chute', 3, 'gran/hooke/history'): (0, 1.592e-07),
    ('chute', 3, 'granular'): (0, 3.051e-07),
    ('shear_cell', 3, 'gran/hooke/history'): (3.944e-05, 1.717e-07),
    ('shear_cell', 3, 'granular'): (0, 2.718e-07),
    ('split_bottom', 3, 'gran/hooke/history'): (3.084e-06, 2.169e-07),
    ('split_bottom', 3, 'granular'): (0, 3.074e-07),
}
#: the estimate is within this factor of the measured cost either way (tests/test_cost.py:
#: every held-out measured run of benchmarks/data/cost_runs.csv is predicted within it)
COST_FACTOR = 1.5
#: bytes per flowing grain and dump frame, particles + contacts (bench_scaling.py)
DUMP_BYTES_PER_GRAIN_FRAME: dict[tuple[str, int], float] = {
    ("shear_cell", 3): 304.0,
    ("chute", 3): 177.0,
    ("chute", 2): 151.0,
    ("annular", 3): 405.0,
    ("split_bottom", 3): 405.0,
}
#: bytes per grain and frame where a cell is not in the table (the largest measured)
DEFAULT_DUMP_BYTES = 405.0
#: CPU cost of a ghost grain relative to an owned one: the extra CPU per step of the 2-rank
#: runs whose ranks kept their cores, over their ghost fraction (annular 0.116 / 0.135,
#: split-bottom 0.124 / 0.141; benchmarks/scaling_limits.py), averaged
GHOST_COST = 0.87
#: a run above this many core-hours asks for confirmation
CONFIRM_CORE_HOURS = 10.0
#: a run above this many GB of dumps asks for confirmation
CONFIRM_DUMP_GB = 2.0
#: the slower pair style: the cost of a pair style not measured
FALLBACK_PAIR_STYLE = "granular"


@dataclass(frozen=True)
class Cost:
    grains: int
    steps: int
    atom_steps: float
    pair_style: str
    throughput: float  # the effective one-rank rate at this size [atom-steps/s]
    core_hours: float  # on one rank
    frames: int
    dump_bytes: float
    factor: float = COST_FACTOR
    #: the step-cost model's (a, b) used
    step_cost: tuple[float, float] = (0.0, 0.0)

    @property
    def dump_gb(self) -> float:
        return self.dump_bytes / 1e9

    def core_hours_at(self, ranks: int, ghosts: float = 0.0) -> float:
        """Core-hours of the run on ``ranks`` ranks: each rank pays the per-step cost ``a``,
        and ``ghosts`` ghost grains per owned grain (:func:`ghost_fraction` of its grid) cost
        :data:`GHOST_COST` of a grain each."""
        a, b = self.step_cost
        return self.steps * (int(ranks) * a
                             + b * self.grains * (1.0 + GHOST_COST * ghosts)) / 3600.0

    def wall_hours_at(self, ranks: int, ghosts: float = 0.0) -> float:
        """Wall-clock hours on ``ranks`` ranks, the work shared evenly between them."""
        return self.core_hours_at(ranks, ghosts) / int(ranks)

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "dump_gb": self.dump_gb,
                "units": {"throughput": "atom-steps/s", "core_hours": "h",
                          "dump_bytes": "B", "factor": "1",
                          "step_cost": ["CPU s / (step rank)", "CPU s / (step grain)"]}}

    def line(self) -> str:
        """One line for people: grains, steps, atom-steps, core-hours (with the model's
        factor), dumps."""
        return (f"{self.grains:,} grains x {self.steps:,} steps = {self.atom_steps:.3g} "
                f"atom-steps; ~{self.core_hours:.3g} core-hours (estimate \u00b1 "
                f"\u00d7{self.factor:g}) at {self.throughput / 1e6:.3g} M atom-steps/s "
                f"({self.pair_style}, 1 rank); {self.frames} dump frames, "
                f"~{_size(self.dump_bytes)}")

    def too_big(self, max_core_hours: float = CONFIRM_CORE_HOURS,
                max_dump_gb: float = CONFIRM_DUMP_GB) -> str | None:
        """Why this run needs confirmation, or None."""
        why = []
        if self.core_hours > max_core_hours:
            why.append(f"~{self.core_hours:.3g} core-hours > {max_core_hours:g}")
        if self.dump_gb > max_dump_gb:
            why.append(f"~{self.dump_gb:.3g} GB of dumps > {max_dump_gb:g} GB")
        return "; ".join(why) or None


def _size(n: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def step_cost_coefficients(kind: str, dimension: int, pair_style: str,
                           table: Mapping[tuple[str, int, str], tuple[float, float]]
                           | None = None) -> tuple[float, float]:
    """``(a, b)`` of the step-cost model for a cell and pair style (fallbacks: module doc)."""
    t = STEP_COST if table is None else table
    styles = {k[2] for k in t}
    style = pair_style if pair_style in styles else FALLBACK_PAIR_STYLE
    key = (kind, int(dimension), style)
    if key in t:
        return t[key]
    same = [v for k, v in t.items() if k[2] == style] or list(t.values())
    return max(same, key=lambda ab: ab[1])


def step_seconds(grains: int, kind: str, dimension: int, pair_style: str, ranks: int = 1,
                 table: Mapping[tuple[str, int, str], tuple[float, float]] | None = None
                 ) -> float:
    """CPU seconds of one step, summed over ``ranks`` ranks: ``ranks * a + b * grains``."""
    a, b = step_cost_coefficients(kind, dimension, pair_style, table)
    return int(ranks) * a + b * max(int(grains), 1)


def effective_throughput(grains: int, pair_style: str, kind: str = "chute",
                         dimension: int = 3) -> float:
    """One-rank rate [atom-steps/s] of ``grains`` grains in a cell: ``grains / t_step``."""
    n = max(int(grains), 1)
    return n / step_seconds(n, kind, dimension, pair_style)


# ------------------------------------------------------------------ the fit and its data
def read_runs(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``bench_cost.py`` table, numbers converted."""
    ints = ("dimension", "grains", "atoms", "steps", "ranks", "cores")
    floats = ("cpu_s", "wall_s", "cpu_use_pct", "cpu_s_per_step", "load1", "load5", "load15")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k in ints:
            r[k] = int(r[k])
        for k in floats:
            r[k] = float(r[k])
    return rows


def run_key(row: Mapping[str, Any]) -> tuple[str, int, str]:
    return (str(row["kind"]), int(row["dimension"]), str(row["pair_style"]))


def fit_step_cost(rows: Iterable[Mapping[str, Any]]
                  ) -> dict[tuple[str, int, str], tuple[float, float]]:
    """``(a, b)`` per (kind, dimension, pair style) from measured rows (any rank count):
    least squares of the relative error ``(ranks a + b grains) / t - 1``, with ``a`` held at 0
    where the free fit makes it negative."""
    groups: dict[tuple[str, int, str], list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(run_key(r), []).append(r)
    out = {}
    for key, rs in groups.items():
        # rows of the linear system [P/t, N/t] . (a, b) = 1
        xs = [(r["ranks"] / r["cpu_s_per_step"], r["grains"] / r["cpu_s_per_step"]) for r in rs]
        s11 = sum(x * x for x, _ in xs)
        s12 = sum(x * y for x, y in xs)
        s22 = sum(y * y for _, y in xs)
        r1 = sum(x for x, _ in xs)
        r2 = sum(y for _, y in xs)
        det = s11 * s22 - s12 * s12
        a = b = math.nan
        if len(rs) >= 2 and det > 1e-12 * s11 * s22:
            a, b = (r1 * s22 - r2 * s12) / det, (s11 * r2 - s12 * r1) / det
        if not a >= 0.0:
            a, b = 0.0, r2 / s22
        out[key] = (a, b)
    return out


def prediction_ratios(rows: Iterable[Mapping[str, Any]],
                      predict: Any) -> list[float]:
    """``predicted / measured`` CPU seconds per step of each row; ``predict(row)`` gives the
    prediction."""
    return [predict(r) / r["cpu_s_per_step"] for r in rows]


def worst_factor(ratios: Sequence[float]) -> float:
    """The largest factor either way among ``predicted / measured`` ratios."""
    return max(max(q, 1.0 / q) for q in ratios)


# ------------------------------------------------------------------ the estimate
def estimate(case: Any, derived: Any | None = None) -> Cost:
    """The cost of ``case`` (a validated :class:`segflow.case.Case`) on one rank."""
    d = derived if derived is not None else derive(case)
    grains, steps = int(d.n_flowing), int(d.total_steps)
    pair_style = str(d.contact["pair_style"])
    kind, dim = str(d.cell.kind), int(d.dimension)
    ab = step_cost_coefficients(kind, dim, pair_style)
    t_step = step_seconds(grains, kind, dim, pair_style)
    atom_steps = float(grains) * steps
    frames = int(d.run_steps // d.dump_every + 1)
    per = DUMP_BYTES_PER_GRAIN_FRAME.get((kind, dim), DEFAULT_DUMP_BYTES)
    return Cost(grains=grains, steps=steps, atom_steps=atom_steps, pair_style=pair_style,
                throughput=max(grains, 1) / t_step, core_hours=steps * t_step / 3600.0,
                frames=frames, dump_bytes=frames * grains * per, step_cost=ab)


# ------------------------------------------------------------------ the halo model
def processor_grid(box: Sequence[float], ranks: int, pattern: str = "* * *"
                   ) -> tuple[int, int, int]:
    """The processor grid LAMMPS picks for ``processors PATTERN`` on ``ranks`` ranks: among
    the factorisations ``Px Py Pz = ranks`` that keep the pattern's fixed entries, the one
    with the least sub-domain surface ``Lx Ly / (Px Py) + Lx Lz / (Px Pz) + Ly Lz / (Py Pz)``
    (LAMMPS's ``procs2box``; a 2D box has ``Pz = 1``). Ties: the first in (Px, Py) order."""
    fixed = [None if p == "*" else int(p) for p in pattern.split()]
    if len(fixed) != 3 or len(box) != 3:
        raise ValueError(f"pattern {pattern!r} and box {box!r} need three entries each")
    lx, ly, lz = (float(v) for v in box)
    best, best_s = None, math.inf
    for px in range(1, ranks + 1):
        if ranks % px:
            continue
        for py in range(1, ranks // px + 1):
            if (ranks // px) % py:
                continue
            pz = ranks // px // py
            g = (px, py, pz)
            if any(f is not None and f != v for f, v in zip(fixed, g, strict=True)):
                continue
            surf = lx * ly / (px * py) + lx * lz / (px * pz) + ly * lz / (py * pz)
            if surf < best_s - 1e-12 * surf:
                best, best_s = g, surf
    if best is None:
        raise ValueError(f"no processor grid {pattern!r} has {ranks} ranks")
    return best


def ghost_fraction(box: Sequence[float], grid: Sequence[int], width: float) -> float:
    """Ghost grains per owned grain of an interior sub-domain at uniform density: each split
    direction (``P > 1``) adds a shell of ``width`` (the ghost cutoff: largest contact
    distance + neighbour skin) on both faces, ``prod(1 + 2 width / l) - 1`` over the split
    directions, ``l = L / P`` the sub-domain's length. Directions not split hold the same
    ghost images as on one rank and do not count."""
    f = 1.0
    for length, p in zip(box, grid, strict=True):
        if int(p) > 1:
            f *= 1.0 + 2.0 * width * int(p) / float(length)
    return f - 1.0


def max_useful_ranks(box: Sequence[float], width: float, pattern: str = "* * *",
                     limit: float = 0.5, max_ranks: int = 4096) -> int:
    """The largest rank count (up to ``max_ranks``) whose LAMMPS processor grid keeps
    :func:`ghost_fraction` at most ``limit``: beyond it a rank spends more on its halo
    (communication, ghost neighbour lists, ghost contacts) than ``limit`` times its own
    grains and adding ranks stops paying."""
    best = 1
    for ranks in range(2, max_ranks + 1):
        try:
            g = processor_grid(box, ranks, pattern)
        except ValueError:
            continue
        if ghost_fraction(box, g, width) <= limit:
            best = ranks
    return best


#: ghost cutoff over the largest grain diameter: the contact distance d_max plus the
#: neighbour skin 0.1 d_max (segflow.render)
GHOST_WIDTH_OVER_DMAX = 1.1


def decomposition(case: Any, derived: Any | None = None) -> tuple[tuple[float, float, float],
                                                                   str, float]:
    """``(box lengths, processors pattern, ghost width)`` of a case's LAMMPS domain, in case
    units: the chute's base (length x width; its height is never split), the 2D chute's
    length, the shear cell's cube, the square around the annular and split-bottom cells'
    outer wall (padded by two largest grains and a wall grain, as the cells build it)."""
    d = derived if derived is not None else derive(case)
    dmax = float(max_diameter(case))
    box, pattern = d.cell.domain(case, d.geometry, dmax)
    return tuple(float(v) for v in box), pattern, GHOST_WIDTH_OVER_DMAX * dmax


def _main(argv: Sequence[str]) -> int:  # pragma: no cover - a maintainer's helper
    """Print STEP_COST fitted to the one-rank rows of a bench_cost.py table."""
    rows = [r for r in read_runs(argv[0]) if r["ranks"] == 1 and r["contact_model"] != "hertz"]
    for key, (a, b) in sorted(fit_step_cost(rows).items()):
        print(f"    {key!r}: ({a:.4g}, {b:.4g}),")
    return 0


if __name__ == "__main__":  # pragma: no cover

    raise SystemExit(_main(sys.argv[1:]))
