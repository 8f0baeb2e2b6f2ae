# Tiny campaign for tests/cluster/test_slurm.py: a 1-rank and a 2-rank DEM job (seconds each).
# The chute is never run here; a campaign needs one to name as its calibration chute.
campaign: cluster-test
parameters: calibrated
calibration_chute: chute
cases:
  one:
    preset: shear-bancroft-johnson-2021-reduced
    description: 134 grains -> 1 rank (atoms_per_task 150)
    overrides:
      cell: {box_d: 5.0}
      run: {settle_time: 0.1, duration: 0.1}
      output: {dump_interval: 0.01, thermo_interval: 0.01}
  two:
    preset: shear-bancroft-johnson-2021-reduced
    description: 232 grains -> 2 ranks
    overrides:
      cell: {box_d: 6.0}
      run: {settle_time: 0.1, duration: 0.1}
      output: {dump_interval: 0.01, thermo_interval: 0.01}
  chute:
    preset: chute-coupled-ngf-reduced
    description: named as the calibration chute only
    overrides:
      cell: {length_d: 6.0, width_d: 5.0, height_d: 8.0}
      run: {settle_time: 5.0, duration: 5.0}
mpi:
  max_tasks: 2
  atoms_per_task: 150
postprocess:
  nbins: 4
  window: 1
  shear_blocks: 2
