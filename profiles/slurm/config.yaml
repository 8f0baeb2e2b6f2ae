# SLURM cluster: snakemake --workflow-profile profiles/slurm [--configfile config/paper.yaml]
# needs: pip install snakemake-executor-plugin-slurm
# Edit slurm_account / slurm_partition for your site; partitions and accounts live only here.
executor: slurm
jobs: 100
latency-wait: 60
rerun-incomplete: true
retries: 1
printshellcmds: true
default-resources:
  slurm_account: "CHANGE_ME"
  slurm_partition: "compute"
  mpi: srun
  mem_mb: 4000
  runtime: 60
  cpus_per_task: 1
set-resources:
  dem:
    mpi: srun
