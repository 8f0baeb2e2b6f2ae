"""Run one DEM case (glue over segflow.run.run_case).

The engine starts on ``{resources.tasks}`` ranks through ``{resources.mpi}`` (mpirun locally,
``srun --mpi=pmi2`` on SLURM); a 1-rank job has no ``mpi`` resource and runs it directly.
run_case runs in ``results/dem/<case>.running`` and renames it only on success, so a
failed job leaves no output. A job killed at its time limit is resumed from its newest
restart checkpoint when the scheduler (or the user) runs it again (``resume=True``); a job
rerun because its case changed starts afresh and keeps the old case's partial run aside as
``<case>.running.stale-<hash>`` (``changed_case="set-aside"``): in a workflow a changed case
is the normal reason to rerun.
"""

import sys
import traceback

from segflow.case import load_case
from segflow.run import print_progress, run_case

with open(snakemake.log[0], "w") as log:
    sys.stderr = log
    try:
        case = load_case(snakemake.input[0])
        run_case(case, snakemake.output[0], nprocs=int(snakemake.resources.tasks),
                 launcher=snakemake.resources.get("mpi", "mpirun"), overwrite=True,
                 resume=True, changed_case="set-aside", progress=print_progress(log))
    except BaseException:  # the reason belongs in the job's log, not a closed stream
        traceback.print_exc(file=log)
        raise
