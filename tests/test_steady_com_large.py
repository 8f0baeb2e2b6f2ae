"""Run to a steady degree of segregation: ``run.steady.observable: com_large``.

The thermo table gets a column ``com_large``, the large grains' centre of mass along the bed
normal (z in 3D, y in the 2D chute). On real LAMMPS runs it must be the mass-weighted mean
bed-normal coordinate of the large grains in the particle dump at the same steps, before and
after the driver continues a chunk from ``final.restart``; a criterion no run can meet makes
the driver continue to ``max_duration`` and record the observable it tested.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from dumpio import frames

from segflow.case import CaseError, load_case
from segflow.engines import liggghts
from segflow.presets import preset
from segflow.render import base_context, render_case, render_script
from segflow.run import run_case, thermo_table

#: what the column adds to a LAMMPS script (3D: the z component of the centre of mass)
COM_LINES = ("group           th_large type 2", "compute         th_com th_large com")


def _steady(observable: str = "com_large", **over: object) -> dict:
    return {"max_duration": 2.0, "observable": observable, **over}


def _chute(dim: int, **steady: object) -> dict:
    """A small 3D (8 x 6 x 10 d) or 2D (30 x 15 d) chute with a size spread (unequal masses
    inside each class: the mass-weighted mean differs from the plain one)."""
    name = "chute-coupled-ngf-reduced" if dim == 3 else "chute2d-large-grains-friction-reduced"
    return preset(name, grains={"spread": 0.1},
                  run={"settle_time": 1.0, "duration": 1.0, "steady": _steady(**steady)},
                  output={"dump_interval": 0.25, "thermo_interval": 0.25})


# --------------------------------------------------------------------------- validation
def test_com_large_is_refused_where_there_is_no_height_to_track():
    shear = preset("shear-bancroft-johnson-2021-reduced",
                   run={"duration": 1.0, "steady": _steady()})
    with pytest.raises(CaseError, match=r"field 'run\.steady\.observable' = 'com_large': cell "
                       r"kind 'shear_cell' has no bed normal.*allowed here: 'ke'"):
        load_case(shear)
    shear["run"]["steady"]["observable"] = "ke"
    load_case(shear)                                  # the kinetic energy is fine there
    none_large = _chute(3)
    none_large["grains"]["volume_fractions"] = {"small": 1.0, "large": 0.0}
    with pytest.raises(CaseError, match=r"run\.steady\.observable.*no large grains to track"):
        load_case(none_large)
    with pytest.raises(CaseError, match=r"run\.steady\.observable"):
        load_case(_chute(3, observable="com_small"))  # not on the fixed list


# --------------------------------------------------------------------------- rendering
@pytest.mark.parametrize("dim, component", [(3, 3), (2, 2)])
def test_rendered_chute_has_the_column_in_both_the_first_and_the_resumed_script(dim, component):
    case = load_case(_chute(dim))
    for restart in (None, "final.restart"):
        script = render_script(case, restart_file=restart)
        assert all(line in script for line in COM_LINES)
        assert f"variable        th_com_large equal c_th_com[{component}]\n" in script
        (table,) = [ln for ln in script.splitlines() if ln.startswith("fix             thermo_t")]
        assert table.endswith('\tdmin\tcom_large"') and '${th_dmin}\t${th_com_large}"' in table
        assert ("append" in table) == (restart is not None)


def test_kinetic_energy_cases_render_without_the_column():
    """observable 'ke' (given or by default) renders the script of a case without run.steady."""
    plain = _chute(3)
    del plain["run"]["steady"]
    want = render_script(load_case(plain))
    assert "th_com" not in want and "com_large" not in want
    for steady in ({"max_duration": 2.0}, _steady("ke")):
        spec = _chute(3)
        spec["run"]["steady"] = steady
        assert render_script(load_case(spec)) == want


@pytest.mark.parametrize("name", ["annular-coupled-ngf-reduced", "split-bottom-reduced"])
def test_rotating_cells_track_the_large_grains_along_gravity(name):
    case = load_case(preset(name, run={"duration": 4.0, "steady": _steady(max_duration=8.0)}))
    script = render_script(case)
    assert all(line in script for line in COM_LINES)
    assert "variable        th_com_large equal c_th_com[3]\n" in script
    assert script.count("compute         th_com th_large com") == 1


def test_liggghts_chute_renders_the_column():
    spec = preset("chute-dem-segregation-reduced", engine="liggghts",
                  contact={"tangential_damping": 0.0},
                  run={"steady": {"max_duration": 4.0, "observable": "com_large"}})
    script = render_script(load_case(spec))
    assert all(line in script for line in COM_LINES)
    assert "variable        th_com_large equal c_th_com[3]\n" in script
    assert '${th_ke}\t${th_com_large}"' in script and 'ke\tcom_large"' in script


# --------------------------------------------------------------------------- real runs
def _production_rows(folder) -> dict[int, float]:
    """step -> com_large of the production stage (the last; steps restart at each stage)."""
    th = thermo_table(folder)
    steps = th["step"].astype(int)
    start = int(np.flatnonzero(np.diff(steps) < 0)[-1]) + 1
    return dict(zip(steps[start:].tolist(), th["com_large"][start:].tolist(), strict=True))


def _check_against_dump(folder, axis: str, d_small: float) -> tuple[int, float, float]:
    """Compare the production stage's com_large rows with the dump frames at the same steps:
    ``(frames, max relative deviation, max relative deviation of the unweighted mean)``."""
    rows = _production_rows(folder)
    fr = frames(folder / "particles.dump")
    got, want, plain = [], [], []
    for f in fr:
        if f["step"] not in rows:   # LIGGGHTS's fix print skips the set-up of a run (step 0)
            continue
        large = f["type"] == 2
        m, h = f["mass"][large], f[axis + "u"][large]   # unwrapped (bounded along it anyway)
        assert np.array_equal(h, f[axis][large])
        got.append(rows[f["step"]])
        want.append(float(np.sum(m * h) / np.sum(m)))
        plain.append(float(h.mean()))
        # a height inside the box, above the rough base (its grains' centres: 0.5 .. 1 d_b)
        lo, hi = f["box"]["xyz".index(axis)][:2]
        assert lo + d_small < want[-1] < hi
    got, want, plain = np.array(got), np.array(want), np.array(plain)
    np.testing.assert_allclose(got, want, rtol=1e-8, atol=0)
    return len(got), float(np.max(np.abs(got / want - 1))), float(np.max(np.abs(plain / want - 1)))


@pytest.mark.dem
@pytest.mark.parametrize("dim", [3, 2])
def test_chunked_run_tracks_the_large_grains_centre_of_mass(tmp_path, dim):
    """Two chunks of 1 time unit (1e6 correlation times cannot be met): the run goes on from
    final.restart to max_duration = 2, records com_large as its observable, and the column
    equals the mass-weighted mean bed-normal coordinate of the large grains of every dump
    frame, in both chunks (rel. 1e-8: the dump prints 10 digits)."""
    folder = run_case(load_case(_chute(dim, min_independent=1e6)), tmp_path / f"chute{dim}d")
    meta = json.loads((folder / "case.json").read_text())
    rec = json.loads((folder / "run.json").read_text())["run"]["steady"]
    assert rec["observable"] == "com_large" and meta["steady"] == rec
    assert rec["verdict"] == "not steady" and rec["hit_max_duration"] is True
    assert rec["chunks"] == 2 and rec["duration_run"] == pytest.approx(2.0)
    assert rec["criterion"].startswith("com_large (height of the large grains' centre of mass")
    log = json.loads((folder / "steady_chunks.json").read_text())
    assert [(c["duration"], c["observable"]) for c in log] == [(1.0, "com_large"),
                                                               (2.0, "com_large")]

    fr = frames(folder / "particles.dump")
    steps = [f["step"] for f in fr]
    end1 = meta["derived"]["run_steps"]  # the first chunk's last step
    assert steps == sorted(set(steps)) and steps[-1] == max(_production_rows(folder)) > end1
    assert sum(s > end1 for s in steps) >= 3     # frames of the resumed chunk are compared
    n, dev, dev_plain = _check_against_dump(folder, meta["depth_axis"], 1.0)
    assert n == len(fr)                          # LAMMPS prints a row at every dump step
    print(f"{dim}D: {n} frames, max |com_large / dump - 1| = {dev:.2g}, unweighted mean off "
          f"by up to {dev_plain:.2g}")
    # the weighting matters (size spread 0.1): the unweighted mean misses by far more
    assert dev_plain > 1e-6


@pytest.mark.dem
@pytest.mark.requires("liggghts")
def test_liggghts_column_is_the_large_grains_centre_of_mass(tmp_path):
    """The LIGGGHTS 3.8 template's column against its own dump (the driver refuses run.steady
    on LIGGGHTS, so the rendered folder is run directly): a 3D chute, 0.05 s pour + 0.05 s."""
    spec = preset("chute-dem-segregation-reduced", engine="liggghts", grains={"spread": 0.1},
                  contact={"tangential_damping": 0.0},
                  run={"settle_time": 0.05, "duration": 0.05,
                       "steady": {"max_duration": 0.1, "observable": "com_large"}},
                  output={"dump_interval": 0.01, "thermo_interval": 0.01})
    case = load_case(spec)
    render_case(case, tmp_path)
    liggghts.run_folder(tmp_path, timeout=120)
    liggghts.finish_outputs(tmp_path, case, base_context(case))
    n, dev, dev_plain = _check_against_dump(tmp_path, "z", case.grains.d_small)
    print(f"LIGGGHTS: {n} frames, max |com_large / dump - 1| = {dev:.2g}, unweighted mean off "
          f"by up to {dev_plain:.2g}")
    assert n >= 4 and dev_plain > 1e-6          # rows at steps 644, 1288, 1932, 2576


@pytest.mark.parametrize(("observable", "goes_on"), [("com_large", True), ("ke", False)])
def test_a_quickening_segregation_is_not_a_runaway_flow(tmp_path, observable, goes_on):
    """The same accelerating rise (quadratic in t, plus noise) in the thermo column: in the
    kinetic energy it is a flow with no steady state and the run stops (``accelerating``); in
    the large grains' centre of mass it is segregation speeding up as the large grains reach
    the surface, and the run goes on to its next chunk (the validation campaign's 2D chute at
    c = 0.15 and 26 deg stopped at t = 200 of 300 before this)."""
    from segflow.run import steady_verdict

    case = load_case(_chute(2, observable=observable, max_duration=3.0))
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 400)
    rise = 5.0 + 40.0 * t**2 + rng.normal(0.0, 0.05, t.size)
    noise = 100.0 + rng.normal(0.0, 0.5, t.size)
    ke, com = (rise, noise) if observable == "ke" else (noise, rise)
    rows = ["step\ttime\tatoms\tke\tdmin\tcom_large"]
    rows += [f"{i}\t{ti:.6f}\t500\t{k:.6f}\t0.99\t{c:.6f}"
             for i, (ti, k, c) in enumerate(zip(t, ke, com, strict=True))]
    (tmp_path / "thermo.tsv").write_text("\n".join(rows) + "\n")
    out = steady_verdict(case, tmp_path)
    rec = out["record"]
    assert out["continue"] is goes_on
    assert rec["verdict"] == ("not steady" if goes_on else "accelerating")
    assert rec["observable"] == observable and rec["hit_max_duration"] is False
    assert ("no runaway flow" in rec["criterion"]) is goes_on
    assert "accelerating: slope of the last quarter" in rec["criterion"]
    log = json.loads((tmp_path / "steady_chunks.json").read_text())
    assert [c["verdict"] for c in log] == [rec["verdict"]]
