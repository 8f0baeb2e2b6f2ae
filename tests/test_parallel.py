"""The driver's check of the parallel layout LAMMPS really got (ranks, OpenMP threads)."""

from __future__ import annotations

import json
import os
import subprocess
import textwrap

import pytest

from segflow.case import load_case
from segflow.engines.lammps import (
    EngineError,
    engine_command,
    engine_env,
    lammps_binary,
    split_launcher,
)
from segflow.lock import read_state
from segflow.parallel import ParallelLayoutError, check_layout, layout_problem, read_layout
from segflow.presets import preset
from segflow.run import run_case


def _tiny_shear():
    return load_case(preset("shear-bancroft-johnson-2021-reduced", cell={"box_d": 5.0},
                            run={"settle_time": 0.2, "duration": 0.1, "restart_interval": 0.05},
                            output={"dump_interval": 0.05, "thermo_interval": 0.01}))


LOG_2x1 = textwrap.dedent("""\
    LAMMPS (22 Jul 2025 - Update 4)
      using 1 OpenMP thread(s) per MPI task
      1 by 1 by 2 MPI processor grid
    Loop time of 0.14 on 2 procs for 1387 steps with 134 atoms
    50.4% CPU use with 2 MPI tasks x 1 OpenMP threads
    """)


def test_read_layout_counts_ranks_from_the_grid_not_the_loop_line():
    # "on 4 procs" counts ranks x threads: the grid (2 x 1 x 1) is the rank count
    text = LOG_2x1.replace("1 by 1 by 2", "2 by 1 by 1").replace("on 2 procs", "on 4 procs")
    text = text.replace("using 1 OpenMP", "using 2 OpenMP").replace("x 1 OpenMP", "x 2 OpenMP")
    lay = read_layout(text)
    assert lay.grids == ((2, 1, 1),) and lay.ranks == (2,) and lay.tasks == (2,)
    assert set(lay.threads) == {2} and lay.starts == 1
    assert layout_problem(lay, 2, omp_threads=2) is None
    msg = layout_problem(lay, 2, omp_threads=1)
    assert "2 OpenMP thread(s)" in msg and "OMP_NUM_THREADS" in msg
    assert layout_problem(read_layout(LOG_2x1), 2) is None
    # a grid of 1 x 1 x 1 for a 2-rank request under srun names the PMI cause
    serial = read_layout(LOG_2x1.replace("1 by 1 by 2", "1 by 1 by 1")
                         .replace("with 2 MPI", "with 1 MPI"))
    msg = layout_problem(serial, 2, launcher="srun")
    assert "1 MPI rank(s)" in msg and "2 were requested" in msg
    assert "--mpi=pmi2" in msg and "MpiDefault" in msg
    # a log that has not reached its grid yet passes while running, not when finished
    assert layout_problem(read_layout("LAMMPS (22 Jul 2025)\n"), 2) is None


def test_check_layout_requires_a_grid_in_a_finished_log(tmp_path):
    log = tmp_path / "log.lammps"
    log.write_text("LAMMPS (22 Jul 2025 - Update 4)\n")
    with pytest.raises(ParallelLayoutError, match="no MPI processor grid"):
        check_layout(log, 1)
    assert check_layout(log, 1, require_grid=False).grids == ()
    log.write_text(LOG_2x1)
    assert check_layout(log, 2).ranks == (2,)
    with pytest.raises(ParallelLayoutError, match="4 were requested"):
        check_layout(log, 4, launcher="mpirun")


def test_launcher_options_are_validated_and_placed_before_the_rank_count():
    assert split_launcher("srun --mpi=pmi2") == ("srun", ["--mpi=pmi2"])
    cmd = engine_command(2, launcher="srun --mpi=pmi2 --cpu-bind=cores")
    assert cmd[:4] == ["srun", "--mpi=pmi2", "--cpu-bind=cores", "-n"] and cmd[4] == "2"
    assert engine_command(1, launcher="srun --mpi=pmi2")[0] == str(lammps_binary())
    for bad in ("srun;rm", "srun --mpi=pmi2;reboot", "srun 'x'", "bash -c", ""):
        with pytest.raises(EngineError, match="launcher"):
            engine_command(2, launcher=bad)


def test_engine_threads_are_forced_not_inherited(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "2")  # what Snakemake exports for a 2-thread job
    monkeypatch.setenv("PMI_FD", "7")  # a job step's PMI socket, not inherited by the engine
    monkeypatch.setenv("PMI_RANK", "0")
    monkeypatch.setenv("PMIX_RANK", "0")
    assert not [k for k in engine_env() if k.startswith(("PMI_", "PMIX_"))]
    assert engine_env()["OMP_NUM_THREADS"] == "1"
    assert engine_env(omp_threads=3)["OMP_NUM_THREADS"] == "3"
    for bad in (0, -1, 1.5, "2", True):
        with pytest.raises(EngineError, match="omp_threads"):
            engine_env(omp_threads=bad)


@pytest.mark.dem
def test_two_rank_run_passes_the_check_and_inherited_threads_do_not_leak(tmp_path,
                                                                         monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "2")
    monkeypatch.setenv("PMI_FD", "250")  # a closed descriptor, as in a 1-task SLURM step
    monkeypatch.setenv("PMI_RANK", "0")
    monkeypatch.setenv("PMI_SIZE", "1")
    one = run_case(_tiny_shear(), tmp_path / "np1", nprocs=1)
    assert set(check_layout(one / "log.lammps", 1).ranks) == {1}
    out = run_case(_tiny_shear(), tmp_path / "np2", nprocs=2)
    lay = check_layout(out / "log.lammps", 2)
    assert set(lay.ranks) == {2} and len(lay.grids) >= 1
    assert set(lay.threads) == {1} and set(lay.tasks) == {2}
    assert json.loads((out / "run.json").read_text())["engine"]["nprocs"] == 2


@pytest.mark.dem
def test_inherited_threads_in_a_log_fail_the_check(tmp_path):
    # the engine started as before this fix (OMP_NUM_THREADS inherited = 2): the check refuses
    work = tmp_path / "w"
    from segflow.case import derive
    from segflow.render import render_case

    case = _tiny_shear()
    derive(case)
    render_case(case, work)
    env = dict(engine_env(), OMP_NUM_THREADS="2")
    subprocess.run(engine_command(1), cwd=work, env=env, check=True, timeout=120,
                   capture_output=True)
    assert set(read_layout((work / "log.lammps").read_text()).threads) == {2}
    with pytest.raises(ParallelLayoutError, match="2 OpenMP thread"):
        check_layout(work / "log.lammps", 1)


@pytest.mark.dem
def test_independent_serial_copies_fail_and_nothing_is_marked_done(tmp_path, monkeypatch):
    """A launcher that starts N serial copies (srun under MpiDefault=none) is caught."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    fake = bindir / "srun"
    # what srun without a PMI plugin does: N copies of the command, no PMI environment
    fake.write_text("#!/bin/sh\n"
                    "[ \"$1\" = -n ] || exit 2\nn=$2; shift 2\n"
                    "i=0; while [ $i -lt $n ]; do \"$@\" & i=$((i+1)); done; wait\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bindir}{os.pathsep}{os.environ['PATH']}")
    final = tmp_path / "bad"
    with pytest.raises(ParallelLayoutError) as err:
        run_case(_tiny_shear(), final, nprocs=2, launcher="srun")
    msg = str(err.value)
    assert "1 MPI rank(s)" in msg and "1 by 1 by 1" in msg and "2 were requested" in msg
    assert "--mpi=pmi2" in msg and "MpiDefault" in msg
    assert not final.exists()  # nothing marked done
    work = tmp_path / "bad.running"
    assert not (work / "run.json").exists()
    assert not (work / "restart.a").exists() and not (work / "restart.b").exists()
    state = read_state(work)
    assert state["state"] == "failed" and state["failure"]["what"] == "parallel layout"
