# Paper-scale campaign: the source papers' set-ups (seeds 000, 001, 003, 004) for cluster runs:
#   snakemake --configfile config/paper.yaml --workflow-profile profiles/slurm
campaign: paper-scale
parameters: calibrated
calibration_chute: chute-seed003

cases:
  chute-seed003:
    preset: chute-seed003
    description: seed 003 3D chute, 40 x 40 x 40 d_s, Hertz, theta = 25 deg, layered start
  chute-seed000:
    preset: chute-seed000
    description: seed 000 inclined plane, H/d = 50, theta = 26 deg, c_l = 0.5
  annular:
    preset: annular-seed000
    description: seed 000 annular shear cell with gravity, R_i = 20 d, R_o = 40 d, H = 30 d

sweeps:
  shear:
    preset: shear-seed001
    description: seed 001 buoyancy cell sweep over B and Phi
    columns: {buoyancy: cell.buoyancy, solid_fraction: cell.solid_fraction}
    table: config/sweeps/shear-paper.tsv
  chute2d:
    preset: chute2d-seed004
    description: seed 004 2D chute at two large fractions
    columns: {large: grains.volume_fractions.large, small: grains.volume_fractions.small}
    table: config/sweeps/chute2d.tsv

mpi:
  launcher: srun
  launcher_args: ["--mpi=pmi2"]   # the mpich wheel needs PMI-2 under srun
  max_tasks: 64
  atoms_per_task: 2000

postprocess:
  nbins: 40
  window: 5
  annular_nr: 20
  annular_nz: 15
