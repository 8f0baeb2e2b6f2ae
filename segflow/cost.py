"""What a DEM run costs before it starts: grains, steps, atom-steps, core-hours, dump volume.

``segflow validate`` and the campaign's dry run print :func:`estimate` for each case; above
:data:`CONFIRM_CORE_HOURS` core-hours or :data:`CONFIRM_DUMP_GB` GB of dumps (``segflow run``
and ``render`` take ``--max-core-hours`` / ``--max-dump-gb``; the campaign has config keys
``confirm.core_hours`` / ``confirm.dump_gb``) a run needs ``--yes`` (or a typed ``yes`` at a
terminal).

The throughputs are *measured* one-rank rates, lower bounds on the cost (ranks add
communication, walls and a contact dump add work):

* ``gran/hooke/history``: 8.74e6 atom-steps/s, ``benchmarks/bench_dem.py`` (segflow's chute
  on its own freshly poured 20,000-grain bed, one rank, this machine idle; README
  "Performance").
* ``granular`` (Hertz, or linear contacts with per-pair damping): the same rate times the
  ratio 0.49 granular / gran/hooke/history measured on one chute case run with both pair
  styles in one process (``benchmarks/bench_pair_styles.py``).

Small systems run slower per atom: every step has a fixed cost (fixes, neighbour-list
bookkeeping, the thermo and watchdog computes, the Lees-Edwards remap) that a few hundred
grains do not amortise. The time of one step is modelled as
``t_step = PER_STEP_OVERHEAD_S + grains / THROUGHPUT[pair_style]``, so the rate tends to the
measured large-system throughput above a few thousand grains. ``PER_STEP_OVERHEAD_S`` =
1.0e-4 s is the median over the reduced shear cells and chutes of the default campaign (283 to
380 grains, gran/hooke/history), from LAMMPS's own loop rate divided by its "% CPU use" (so per
CPU second, whatever the machine's load). Against those runs the model is within a factor of
about 1.6 either way: dense shear cells near jamming (more contacts per grain) run up to 1.5x
slower than estimated, 2D chutes (fewer contacts) up to 1.6x faster; the annular cell's wall
grains (not counted in ``grains``) make it about 2x slower than estimated.

The dump volume is frames x flowing grains x bytes per grain and frame (particles + contacts
dumps), measured per cell by ``benchmarks/bench_scaling.py`` on its runs (README "Scaling up";
split-bottom cells take the annular figure: the same wall columns).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

#: one-rank LAMMPS throughput per pair style [atom-steps / s] (measured; see the module doc)
THROUGHPUT: dict[str, float] = {
    "gran/hooke/history": 8.74e6,
    "granular": 8.74e6 * 0.49,
}
#: fixed cost of one time step [s per CPU] (median of the default campaign's reduced runs)
PER_STEP_OVERHEAD_S = 1.0e-4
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
#: a run above this many core-hours asks for confirmation
CONFIRM_CORE_HOURS = 10.0
#: a run above this many GB of dumps asks for confirmation
CONFIRM_DUMP_GB = 2.0


@dataclass(frozen=True)
class Cost:
    grains: int
    steps: int
    atom_steps: float
    pair_style: str
    throughput: float  # the effective rate at this size [atom-steps/s]
    core_hours: float
    frames: int
    dump_bytes: float

    @property
    def dump_gb(self) -> float:
        return self.dump_bytes / 1e9

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "dump_gb": self.dump_gb,
                "units": {"throughput": "atom-steps/s", "core_hours": "h",
                          "dump_bytes": "B"}}

    def line(self) -> str:
        """One line for people: grains, steps, atom-steps, core-hours, dumps."""
        return (f"{self.grains:,} grains x {self.steps:,} steps = {self.atom_steps:.3g} "
                f"atom-steps; ~{self.core_hours:.3g} core-hours at "
                f"{self.throughput / 1e6:.3g} M atom-steps/s ({self.pair_style}, 1 rank); "
                f"{self.frames} dump frames, ~{_size(self.dump_bytes)}")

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


def effective_throughput(grains: int, pair_style: str) -> float:
    """One-rank rate [atom-steps/s] of a system of ``grains`` grains: ``grains / t_step`` with
    ``t_step = PER_STEP_OVERHEAD_S + grains / THROUGHPUT[pair_style]`` (module docstring)."""
    large = THROUGHPUT.get(pair_style, min(THROUGHPUT.values()))
    n = max(int(grains), 1)
    return n / (PER_STEP_OVERHEAD_S + n / large)


def estimate(case: Any, derived: Any | None = None) -> Cost:
    """The cost of ``case`` (a validated :class:`segflow.case.Case`)."""
    from segflow.case import derive

    d = derived if derived is not None else derive(case)
    grains, steps = int(d.n_flowing), int(d.total_steps)
    pair_style = str(d.contact["pair_style"])
    rate = effective_throughput(grains, pair_style)
    atom_steps = float(grains) * steps
    frames = int(d.run_steps // d.dump_every + 1)
    per = DUMP_BYTES_PER_GRAIN_FRAME.get((d.cell.kind, int(d.dimension)), DEFAULT_DUMP_BYTES)
    return Cost(grains=grains, steps=steps, atom_steps=atom_steps, pair_style=pair_style,
                throughput=rate, core_hours=atom_steps / rate / 3600.0, frames=frames,
                dump_bytes=frames * grains * per)
