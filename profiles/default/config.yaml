# Local runs (laptop): `snakemake` picks this profile up automatically (root Snakefile).
# No `mpi` here: only multi-rank DEM jobs declare it (workflow/rules/dem.smk).
cores: 2
printshellcmds: true
rerun-incomplete: true
keep-going: false
default-resources:
  mem_mb: 2000
  runtime: 60
