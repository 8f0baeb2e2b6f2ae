"""Run one DEM case (glue over segflow.run.run_case).

``{resources.mpi} -n {resources.tasks}`` launches LAMMPS: run_case builds an ``mpirun -n N``
command itself, so for any other launcher (``srun`` on SLURM) the engine command is swapped for
``<launcher> -n N lmp ...``. run_case runs in ``<folder>.running`` and renames it only on
success, so a failed job leaves no output folder.
"""

import sys

import segflow.run as segrun
from segflow.case import load_case
from segflow.engine import engine_command

log = open(snakemake.log[0], "w")
sys.stderr = log
tasks = int(snakemake.resources.tasks)
launcher = snakemake.resources.mpi
if tasks > 1 and launcher != "mpirun":

    def _command(nprocs, script="in.segflow"):
        return [launcher, "-n", str(nprocs), *engine_command(1, script)]

    segrun.engine_command = _command
case = load_case(snakemake.input[0])
segrun.run_case(case, snakemake.output[0], nprocs=tasks, overwrite=True,
                progress=segrun.print_progress(log))
