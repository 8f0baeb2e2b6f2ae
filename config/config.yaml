# Default campaign: reduced cases that finish on a 2-core laptop (see README, "Campaign").
# Schema: workflow/schemas/config.schema.yaml (every key: description, units, default).
campaign: default-reduced
parameters: calibrated
# the 3D chutes: two replicas of one set-up (seeds differ), each predicted from S_r and mu(I)
# fitted on the other (leave-one-out); the 2D chutes take S_r_2d from the one at c = 0.3 (a fit)
# and the c = 0.5 chute is predicted out of sample. Both 3D replicas stop at 400 (two chunks)
# rather than 600, so that the second one keeps the campaign near its 20 min on 2 cores
calibration_chute: chute
calibration_chute_2d: chute2d/large~0.3_small~0.7

cases:
  chute:
    preset: chute-coupled-ngf-reduced
    description: >-
      3D periodic chute on a rough base, theta = 26 deg, d_l/d_s = 2, 8 d_s deep, started layered
      (large below small, as in the DEM chute segregation study); the layers mix, then invert
      (alpha reaches 0.96 by t = 210 sqrt(d/g) and about 1.0 after t = 300) and the flow settles
      to a steady S-profile (production in chunks of 200 until the kinetic energy is steady, at
      most 400); kn/(p d) about 9e3 at the base (rigid limit)
    overrides:
      grains: {size_ratio: 2.0}
      contact: {kn: 40000.0}
      cell: {initial: layered, height_d: 8.0}
      run: {settle_time: 10.0, duration: 200.0, steady: {max_duration: 400.0}}
      output: {dump_interval: 5.0}
  chute_replica:
    preset: chute-coupled-ngf-reduced
    description: the chute's set-up with another seed (placement, sizes, velocities)
    overrides:
      grains: {size_ratio: 2.0}
      contact: {kn: 40000.0}
      cell: {initial: layered, height_d: 8.0}
      run: {settle_time: 10.0, duration: 200.0, steady: {max_duration: 400.0}, seed: 4242}
      output: {dump_interval: 5.0}
  annular:
    preset: annular-coupled-ngf-reduced
    description: small annular shear cell with gravity (R_i = 5 d, R_o = 10 d, H = 6 d)
    overrides:
      run: {settle_time: 12.0, duration: 40.0}
      output: {dump_interval: 1.0}

sweeps:
  shear:
    preset: shear-bancroft-johnson-2021-reduced
    description: >-
      Lees-Edwards buoyancy cell (Bancroft & Johnson 2021) at three solid fractions (I about 0.38,
      0.2, 0.1), each at two buoyancies inside the paper's window B-tilde = 4e-3 and 1e-2
    overrides:
      run: {settle_time: 10.0, duration: 70.0}
      output: {dump_interval: 1.0}
    columns: {buoyancy: cell.buoyancy, solid_fraction: cell.solid_fraction}
    table: config/sweeps/shear.tsv
  chute2d:
    preset: chute2d-large-grains-friction-reduced
    description: >-
      2D chute of disks ("How large grains increase bulk friction in bi-disperse granular chute
      flows": d_L/d_S = 2 with 8 % spread, mu = 0.5, e = 0.25, theta = 24 deg), 30 x 15 d_S,
      mixed start, at two large fractions; large disks rise towards the top for about
      200 sqrt(d/g) and the kinetic energy rises with them (chunks of 150 until it is steady, at
      most 600)
    overrides:
      run: {settle_time: 10.0, duration: 150.0, steady: {max_duration: 600.0}}
      output: {dump_interval: 5.0}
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
