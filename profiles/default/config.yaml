# Local runs (laptop): `snakemake` picks this profile up automatically (root Snakefile).
cores: 2
printshellcmds: true
rerun-incomplete: true
keep-going: false
default-resources:
  mpi: mpirun
  mem_mb: 2000
  runtime: 60
