# Software of every rule (snakemake --sdm conda). The project itself is installed from the
# repository root (two levels above this file) with its optional workflow dependencies.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e ../..
      - lammps
      - mpich
      - pandas
      - matplotlib
