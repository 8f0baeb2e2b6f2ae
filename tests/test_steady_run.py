"""Run to a steady state: the driver continues a finished chunk from its restart (run.steady)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from dumpio import frames

from segflow.case import CaseError, load_case
from segflow.presets import preset
from segflow.run import run_case, thermo_table


def _spec(**run):
    spec = preset("shear-bancroft-johnson-2021-reduced",
                  run={"settle_time": 1.0, "duration": 1.0, **run},
                  output={"dump_interval": 0.25, "thermo_interval": 0.02})
    spec["cell"]["box_d"] = 5.0
    return spec


def test_max_duration_shorter_than_a_chunk_is_refused():
    with pytest.raises(CaseError, match=r"steady\.max_duration = 0\.5 is shorter than one chunk"):
        load_case(_spec(steady={"max_duration": 0.5}))
    with pytest.raises(CaseError, match=r"run\.steady\.observable"):
        load_case(_spec(steady={"max_duration": 2.0, "observable": "shell"}))


@pytest.mark.dem
def test_unsteady_run_continues_in_chunks_and_matches_a_straight_run(tmp_path):
    """A criterion no run can meet (1e6 correlation times) forces the chunks: the run goes on
    from final.restart to max_duration, is marked not steady, and its trajectory is the one a
    run straight to max_duration follows (same frames, same positions up to the chunk end)."""
    chunked = run_case(load_case(_spec(steady={"max_duration": 2.0,
                                               "min_independent": 1e6})), tmp_path / "chunked")
    straight = run_case(load_case(_spec(duration=2.0)), tmp_path / "straight")
    rec = json.loads((chunked / "run.json").read_text())["run"]["steady"]
    assert rec["verdict"] == "not steady" and rec["hit_max_duration"] is True
    assert rec["chunks"] == 2 and rec["duration_run"] == pytest.approx(2.0)
    assert rec["t_start"] is None and "correlation times" in rec["criterion"]
    assert json.loads((chunked / "case.json").read_text())["steady"] == rec
    log = json.loads((chunked / "steady_chunks.json").read_text())
    assert [c["duration"] for c in log] == [1.0, 2.0]

    fc, fs = frames(chunked / "particles.dump"), frames(straight / "particles.dump")
    # every frame once, in order, the same steps as the straight run
    assert [f["step"] for f in fc] == [f["step"] for f in fs]
    end1 = json.loads((chunked / "case.json").read_text())["derived"]["run_steps"]
    k = max(i for i, f in enumerate(fs) if f["step"] <= end1)
    assert np.array_equal(fc[k]["xu"], fs[k]["xu"])             # identical to the chunk end
    # after it the same trajectory goes on: not bitwise (LAMMPS's setup after read_restart
    # perturbs the damping and tangential history by ~1e-4, which the flow's chaos then
    # amplifies), so the next frame's positions agree to a small fraction of a grain and of
    # the distance the grains moved
    moved = np.abs(fs[k + 1]["xu"] - fs[k]["xu"]).mean()
    dev = np.abs(fc[k + 1]["xu"] - fs[k + 1]["xu"]).mean()
    assert dev < 0.05 * 1.0 and dev < 0.2 * moved
    # run.json reports the whole driver call: both engine invocations, their summed wall
    # time, the whole run's step count (as the straight run's), and no resume of its own
    run_c = json.loads((chunked / "run.json").read_text())["run"]
    run_s = json.loads((straight / "run.json").read_text())["run"]
    segs = run_c["segments"]
    assert [s["resumed_from"] for s in segs] == [None, {"file": "final.restart",
                                                       "step": end1}]
    assert run_c["resumed_from"] is None and run_s["resumed_from"] is None
    assert run_c["wall_s"] == pytest.approx(sum(s["wall_s"] for s in segs), rel=1e-12)
    assert all(s["wall_s"] > 0 for s in segs)
    assert run_c["total_steps"] == run_s["total_steps"] == run_c["steps_run"]
    assert sum(s["steps"] for s in segs) == run_s["steps_run"] == run_s["total_steps"]
    assert run_c["watchdog"]["max_overlap_lower_bound_d"] == max(
        s["max_overlap_lower_bound_d"] for s in segs)
    th_c, th_s = thermo_table(chunked), thermo_table(straight)
    assert np.array_equal(th_c["step"], th_s["step"])
    assert th_c["time"][-1] == pytest.approx(2.0, rel=0.02)


def test_steady_runs_are_refused_on_an_engine_without_final_restart_continuation(tmp_path):
    from segflow.run import RunRefused

    spec = preset("chute-dem-segregation-reduced", engine="liggghts",
                  contact={"tangential_damping": 0.0})
    spec["run"] = {**spec["run"], "steady": {"max_duration": 2 * spec["run"]["duration"]}}
    with pytest.raises(RunRefused, match="implemented for engine 'lammps' only"):
        run_case(load_case(spec), tmp_path / "x")
    assert not (tmp_path / "x").exists() and not (tmp_path / "x.running").exists()


@pytest.mark.dem
def test_steady_run_stops_at_the_first_chunk_whose_kinetic_energy_is_steady(tmp_path):
    """The path of the default campaign: ``run.steady`` on the kinetic energy with the
    default criterion (slope within 3 sigma, 10 correlation times). The tiny shear cell's
    kinetic energy is steady within its first chunk of 1 time unit after a settle of 1: the
    run stops there, well before ``max_duration``, and says so."""
    folder = run_case(load_case(_spec(steady={"max_duration": 4.0})), tmp_path / "s")
    rec = json.loads((folder / "run.json").read_text())["run"]["steady"]
    assert rec["verdict"] == "steady" and rec["hit_max_duration"] is False
    assert rec["chunks"] == 1 and rec["duration_run"] == pytest.approx(1.0)
    assert 0.0 <= rec["t_start"] <= 0.5               # MSER cuts at most half the window
    assert rec["mean_err"] > 0 and rec["mean"] > 10 * rec["mean_err"]
    th = thermo_table(folder)
    last = int(np.flatnonzero(np.diff(th["step"]) < 0)[-1]) + 1
    assert th["time"][-1] == pytest.approx(1.0, abs=0.02)   # it stopped at the chunk end
    # the verdict is the test of that stage's kinetic energy
    from postprocess.steady import steady_window

    again = steady_window(th["time"][last:], th["ke"][last:], observable="ke")
    assert again.verdict == "steady" and again.t_start == pytest.approx(rec["window_start"])
    assert json.loads((folder / "steady_chunks.json").read_text())[0]["verdict"] == "steady"
    assert json.loads((folder / "run.json").read_text())["run"]["flow"]["state"] == "driven"
