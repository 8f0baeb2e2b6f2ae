"""The cost model against measured runs (benchmarks/data/cost_runs.csv, bench_cost.py).

The model (segflow.cost: t_step = ranks * a + b * grains per cell kind, dimension and pair
style) is fitted to the one-rank runs at the smallest and the largest size of each cell and
pair style, and must predict every other measured run (the middle sizes, the Hertz chute
through the linear contacts' fit of pair_style granular, the 2-rank runs whose ranks kept
their cores) within COST_FACTOR, the factor that `segflow validate` quotes. The
constant-throughput model (one atom-steps/s figure per pair style) fails that check on the
same rows, so the check can tell a wrong model. The halo model is checked on slabs and
columns of a periodic box, where the ghost count is exact.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from segflow import cost
from segflow.case import CaseWarning, derive, load_case
from segflow.presets import PRESETS

DATA = Path(__file__).resolve().parents[1] / "benchmarks" / "data" / "cost_runs.csv"
CELLS = {("chute", 3), ("chute", 2), ("shear_cell", 3), ("annular", 3), ("split_bottom", 3)}
#: one-rank throughputs of the constant-throughput model [atom-steps/s per pair style]
CONSTANT_THROUGHPUT = {"gran/hooke/history": 8.74e6, "granular": 8.74e6 * 0.49}


@pytest.fixture(scope="module")
def runs():
    return cost.read_runs(DATA)


#: a multi-rank run whose ranks ran less than this share of its loop (LAMMPS's % CPU use)
#: shared its cores with other work
MIN_CPU_USE_PCT = 70.0


def _oversubscribed(r) -> bool:
    """A multi-rank run whose ranks were descheduled for much of the loop (% CPU use below
    MIN_CPU_USE_PCT): a rank that waits for a descheduled partner spins in MPI, and that
    waiting counts as CPU time."""
    return r["ranks"] > 1 and r["cpu_use_pct"] < MIN_CPU_USE_PCT


def _split(rows):
    """(training, held out): training = the one-rank linear-contact runs at the smallest and
    the largest size of each (cell, pair style); every other row is held out, except the
    multi-rank runs whose ranks were descheduled."""
    one = [r for r in rows if r["ranks"] == 1 and r["contact_model"] == "linear"]
    train = []
    for key in {cost.run_key(r) for r in one}:
        rs = sorted((r for r in one if cost.run_key(r) == key), key=lambda r: r["grains"])
        train += [rs[0], rs[-1]]
    ids = {id(r) for r in train}
    return train, [r for r in rows if id(r) not in ids and not _oversubscribed(r)]


def _model(table):
    return lambda r: cost.step_seconds(r["grains"], r["kind"], r["dimension"], r["pair_style"],
                                       r["ranks"], table)


def test_the_data_cover_every_cell_both_pair_styles_and_two_ranks_with_their_provenance(runs):
    keys = {cost.run_key(r) for r in runs}
    for kind, dim in CELLS:
        for style in ("gran/hooke/history", "granular"):
            sizes = sorted(r["grains"] for r in runs
                           if cost.run_key(r) == (kind, dim, style) and r["ranks"] == 1)
            assert len(sizes) >= 3 and sizes[-1] > 5 * sizes[0], (kind, dim, style, sizes)
        assert any(r["ranks"] == 2 and (r["kind"], r["dimension"]) == (kind, dim)
                   for r in runs), (kind, dim)
    assert {k[2] for k in keys} == {"gran/hooke/history", "granular"}
    assert any(r["contact_model"] == "hertz" for r in runs)
    for r in runs:
        # CPU seconds = loop time x ranks x % CPU use, per step = over the measured steps
        assert r["cpu_s"] == pytest.approx(r["wall_s"] * r["ranks"] * r["cpu_use_pct"] / 100,
                                           rel=1e-3, abs=1e-4)
        assert r["cpu_s_per_step"] == pytest.approx(r["cpu_s"] / r["steps"], rel=1e-3)
        assert r["load1"] >= 0 and r["date"].startswith("20") and r["lammps_version"]
        assert r["command"].startswith("python benchmarks/bench_cost.py")


def test_the_model_fitted_to_part_of_the_runs_predicts_the_held_out_runs_within_its_factor(
        runs):
    train, held = _split(runs)
    assert len(held) >= 12
    table = cost.fit_step_cost(train)
    ratios = cost.prediction_ratios(held, _model(table))
    worst = cost.worst_factor(ratios)
    assert worst <= cost.COST_FACTOR, sorted(
        zip(ratios, (r["command"] for r in held), strict=True))
    # and the factor is not padded: it is within 1.5x of the worst held-out miss
    assert 1.5 * worst >= cost.COST_FACTOR


def test_the_constant_throughput_model_fails_the_same_check(runs):
    _, held = _split(runs)
    ratios = cost.prediction_ratios(
        held, lambda r: r["grains"] / CONSTANT_THROUGHPUT[r["pair_style"]])
    assert cost.worst_factor(ratios) > cost.COST_FACTOR


def test_the_estimate_uses_the_fit_of_all_one_rank_runs(runs):
    """STEP_COST is what fit_step_cost gives on the committed one-rank linear-contact rows
    (to the 4 digits printed by python -m segflow.cost)."""
    one = [r for r in runs if r["ranks"] == 1 and r["contact_model"] == "linear"]
    fitted = cost.fit_step_cost(one)
    assert set(fitted) == set(cost.STEP_COST)
    for key, (a, b) in fitted.items():
        a0, b0 = cost.STEP_COST[key]
        assert a0 == pytest.approx(a, rel=1e-3, abs=1e-9) and b0 == pytest.approx(b, rel=1e-3)
    # and the model as committed predicts every measured row within the factor
    fair = [r for r in runs if not _oversubscribed(r)]
    assert cost.worst_factor(cost.prediction_ratios(fair, _model(None))) <= cost.COST_FACTOR


def test_descheduled_two_rank_runs_cost_more_cpu_than_the_model_says(runs):
    """The 2-rank rows whose ranks got a quarter of a core (the 2 cores shared with other
    work) cost more CPU per step than the model's (a rank's spinning while the other is
    descheduled counts), which is why they are data for docs/performance.md but not held-out
    rows of the factor test; the 2-rank rows that kept their cores are held out."""
    busy = [r for r in runs if _oversubscribed(r)]
    assert busy and all(q < 1.0 for q in cost.prediction_ratios(busy, _model(None)))
    assert any(r["ranks"] == 2 for r in _split(runs)[1])


def test_the_estimate_is_the_model_times_the_steps_and_says_its_factor():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CaseWarning)
        case = load_case(PRESETS["annular-coupled-ngf"])
    d, c = derive(case), cost.estimate(case)
    a, b = cost.STEP_COST[("annular", 3, d.contact["pair_style"])]
    assert c.core_hours == pytest.approx(d.total_steps * (a + b * d.n_flowing) / 3600,
                                         rel=1e-12)
    # on P ranks every rank pays the fixed cost a; the grains' cost b N is shared
    assert c.core_hours_at(8) == pytest.approx(d.total_steps * (8 * a + b * d.n_flowing) / 3600,
                                               rel=1e-12)
    assert c.wall_hours_at(8) == pytest.approx(c.core_hours_at(8) / 8, rel=1e-12)
    text = c.line()
    assert f"estimate \u00b1 \u00d7{cost.COST_FACTOR:g}" in text and "lower bound" not in text
    assert c.to_json()["factor"] == cost.COST_FACTOR


def test_unmeasured_pair_styles_and_cells_take_the_dearer_figures():
    assert cost.step_cost_coefficients("chute", 3, "nope") == cost.STEP_COST[
        ("chute", 3, "granular")]
    dearest = max(b for (_, _, s), (_, b) in cost.STEP_COST.items() if s == "granular")
    assert cost.step_cost_coefficients("nope", 3, "granular")[1] == dearest


# ------------------------------------------------------------------ the halo model
def test_the_ghost_cost_is_the_measured_extra_cpu_per_ghost_grain(runs):
    """GHOST_COST: the extra CPU per step of each 2-rank run whose ranks kept their cores over
    its 1-rank twin, divided by the ghost fraction of that run's own 2-rank grid (rebuilt as
    bench_cost.py built the case), averaged."""
    from benchmarks.bench_cost import sized_case

    per_ghost = []
    for r2 in (r for r in runs if r["ranks"] == 2 and not _oversubscribed(r)):
        twin = next(r for r in runs if r["ranks"] == 1 and r["cell"] == r2["cell"]
                    and r["pair_style"] == r2["pair_style"] and r["grains"] == r2["grains"])
        target = int(r2["command"].split("--sizes ")[1].split()[0])  # the size asked for
        case = sized_case(r2["cell"], target, r2["pair_style"], 100, 0)
        assert derive(case).n_flowing == r2["grains"]
        box, pattern, w = cost.decomposition(case)
        g2 = cost.ghost_fraction(box, cost.processor_grid(box, 2, pattern), w)
        per_ghost.append((r2["cpu_s_per_step"] / twin["cpu_s_per_step"] - 1.0) / g2)
    assert len(per_ghost) >= 2
    assert pytest.approx(sum(per_ghost) / len(per_ghost), abs=0.01) == cost.GHOST_COST
    # a ghost costs about an owned grain (it is integrated by its owner, but its contacts are
    # computed on both ranks): neither free nor several grains' worth
    assert all(0.5 < q < 1.5 for q in per_ghost)


def test_slabs_of_a_periodic_box_have_the_exact_ghost_fraction_and_rank_limit():
    """Slabs (grid P x 1 x 1) of length L / P with a ghost shell of width w on both faces
    hold 2 w P / L ghosts per owned grain at uniform density: at most 50 % up to
    P = L / (4 w), exactly 10 slabs for L = 40, w = 1."""
    box, w = (40.0, 5.0, 5.0), 1.0
    assert cost.processor_grid(box, 7, "* 1 1") == (7, 1, 1)
    for p in (1, 2, 5, 10, 11):
        assert cost.ghost_fraction(box, (p, 1, 1), w) == pytest.approx(
            0.0 if p == 1 else 2 * w * p / 40.0, rel=1e-12)
    assert cost.max_useful_ranks(box, w, "* 1 1", limit=0.5, max_ranks=64) == 10
    assert cost.max_useful_ranks(box, w, "* 1 1", limit=0.55, max_ranks=64) == 11


def test_columns_of_a_square_box_follow_lammps_grid_choice_and_the_shell_product():
    """A square base split * * 1: LAMMPS's least-surface grid is k x k for P = k^2, and an
    interior column's ghost shell is (1 + 2 w k / L)^2 - 1 of its grains."""
    box, w = (80.0, 80.0, 30.0), 1.65
    assert cost.processor_grid(box, 16, "* * 1") == (4, 4, 1)
    assert cost.processor_grid(box, 8, "* * 1") in {(2, 4, 1), (4, 2, 1)}
    # 40 x 10 x 60 on 4 ranks: surfaces 1100 (2 x 1 x 2) < 1150 (1 x 1 x 4) < 1300 (4 x 1 x 1)
    assert cost.processor_grid((40.0, 10.0, 60.0), 4, "* * *") == (2, 1, 2)
    k_max = max(k for k in range(1, 40) if (1 + 2 * w * k / 80.0) ** 2 - 1 <= 0.5)
    assert cost.ghost_fraction(box, (4, 4, 1), w) == pytest.approx(
        (1 + 2 * w * 4 / 80.0) ** 2 - 1, rel=1e-12)
    p = cost.max_useful_ranks(box, w, "* * 1", max_ranks=256)
    assert k_max**2 <= p < (k_max + 1) ** 2
    frac = [cost.ghost_fraction(box, cost.processor_grid(box, n, "* * 1"), w)
            for n in range(1, 257)]
    assert frac[p - 1] <= 0.5 and all(f > 0.5 for f in frac[p:])


@pytest.mark.parametrize("name", ["chute-coupled-ngf-reduced",
                                  "chute2d-large-grains-friction-reduced",
                                  "shear-bancroft-johnson-2021-reduced",
                                  "annular-coupled-ngf-reduced", "split-bottom-reduced"])
def test_the_halo_model_uses_the_processor_grid_each_template_sets(name, tmp_path):
    from segflow.render import render_case

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CaseWarning)
        case = load_case(PRESETS[name])
    script = render_case(case, tmp_path / "r")["script"].read_text()
    lines = [ln.split(None, 1)[1].strip() for ln in script.splitlines()
             if ln.startswith("processors")]
    _, pattern, w = cost.decomposition(case)
    assert lines == ([] if pattern == "* * *" else [pattern])
    # the ghost width is the neighbour cutoff: the largest diameter plus the script's skin
    skin = float(next(ln.split()[1] for ln in script.splitlines()
                      if ln.startswith("neighbor")))
    dmax = max(case.grains.d_small, case.grains.d_large) * (1 + case.grains.spread)
    assert w == pytest.approx(dmax + skin, rel=1e-9)
