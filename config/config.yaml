# Default campaign: reduced cases that finish on a 2-core laptop (see README, "Campaign").
# Schema: workflow/schemas/config.schema.yaml (every key: description, units, default).
campaign: default-reduced
parameters: calibrated
calibration_chute: chute

cases:
  chute:
    preset: chute-coupled-ngf-reduced
    description: 3D periodic chute, theta = 26 deg, d_l/d_s = 1.5, layered start (large below small, DEM chute segregation paper); the layers invert
    overrides:
      cell: {initial: layered}
      run: {settle_time: 10.0, duration: 200.0}
      output: {dump_interval: 4.0}
  annular:
    preset: annular-coupled-ngf-reduced
    description: small annular shear cell with gravity (R_i = 5 d, R_o = 10 d, H = 6 d)
    overrides:
      run: {settle_time: 12.0, duration: 40.0}
      output: {dump_interval: 1.0}

sweeps:
  shear:
    preset: shear-bancroft-johnson-2021-reduced
    description: Lees-Edwards buoyancy cell (Bancroft & Johnson 2021), sweep over buoyancy b and solid fraction Phi (sets I)
    overrides:
      run: {settle_time: 6.0, duration: 80.0}
      output: {dump_interval: 1.0}
    columns: {buoyancy: cell.buoyancy, solid_fraction: cell.solid_fraction}
    table: config/sweeps/shear.tsv
  chute2d:
    preset: chute2d-large-grains-friction-reduced
    description: 2D chute of disks (2D large-grains-friction chute paper), two large fractions
    overrides:
      run: {settle_time: 10.0, duration: 100.0}
    columns: {large: grains.volume_fractions.large, small: grains.volume_fractions.small}
    table: config/sweeps/chute2d.tsv

mpi:
  launcher: mpirun
  max_tasks: 1
  atoms_per_task: 5000

postprocess:
  nbins: 16
  window: 2
  annular_nr: 5
  annular_nz: 6

continuum:
  sample_times: 4

report:
  screenshot: true
