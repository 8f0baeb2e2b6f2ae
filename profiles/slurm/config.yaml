# SLURM cluster: snakemake --workflow-profile profiles/slurm [--configfile config/paper.yaml]
# Needs snakemake-executor-plugin-slurm (pip install -e ".[cluster]"; tested with 2.8.x).
# Tested end to end against SLURM 22.05 on one node (tests/cluster/).
#
# The site's choices (edit them here; they live only in this file):
#   slurm_account, slurm_partition  your allocation; with accounting (slurmdbd) the plugin
#                                   refuses an account it cannot find in sacctmgr.
#   slurm-status-command            how job states are queried: `squeue` works everywhere;
#                                   `sacct` (the plugin's default) needs accounting, and where
#                                   sacct says "accounting storage is disabled" the plugin
#                                   loses track of running jobs and Snakemake waits forever.
#   config: mpi ...                 how a multi-rank DEM job starts LAMMPS: srun with PMI-2 is
#                                   what the mpich wheel's MPI needs (`srun --mpi=list` shows
#                                   what the site has). A 1-rank job runs LAMMPS directly.
# A `--config` on the command line replaces this `config:` entry as a whole (Snakemake's rule
# for profile keys): repeat the mpi launcher there, or put it in the campaign file. Should it
# be lost, the driver still refuses a run whose LAMMPS log shows fewer ranks than asked.
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
retries: 1                       # a DEM job killed at its time limit resumes from its checkpoint,
                                 # with mpi.retry_runtime_factor (default 2) x its time limit, at
                                 # most mpi.max_runtime (the partition's): a run longer than that
                                 # is a chain of attempts, which retries must cover
                                 # (benchmarks/paper_bill.py counts them)
printshellcmds: true
slurm-status-command: squeue
config:
  mpi: {launcher: srun, launcher_args: ["--mpi=pmi2"]}
default-resources:
  slurm_account: "CHANGE_ME"
  slurm_partition: "compute"
  mem_mb: 2000                   # the job's two nested Snakemake processes (~400 MB) + work
  runtime: 60
  cpus_per_task: 1
# DEM jobs size tasks, runtime and mem_mb themselves (config key mpi.*, workflow/rules/dem.smk)
