# Tiny campaign for tests/workflow/test_campaign.py: every stage, a couple of minutes on 2 cores.
campaign: tiny-test
parameters: calibrated
calibration_chute: chute
# the 2D pair: S_r_2d fitted on c = 0.3 (role "calibration"), c = 0.5 predicted out of sample
calibration_chute_2d: chute2d/large~0.3_small~0.7
cases:
  chute:
    preset: chute-coupled-ngf-reduced
    description: tiny 3D chute, layered start
    overrides:
      cell: {length_d: 6.0, width_d: 5.0, height_d: 8.0, initial: layered}
      run: {settle_time: 5.0, duration: 24.0}
      output: {dump_interval: 1.5, thermo_interval: 1.0}
  annular:
    preset: annular-coupled-ngf-reduced
    description: tiny annular cell
    overrides:
      cell: {inner_radius_d: 4.0, outer_radius_d: 7.0, height_d: 4.0}
      run: {settle_time: 10.0, duration: 6.0}
      output: {dump_interval: 1.0, thermo_interval: 1.0}
sweeps:
  shear:
    preset: shear-bancroft-johnson-2021-reduced
    description: tiny buoyancy-cell sweep
    overrides:
      cell: {box_d: 6.0}
      run: {settle_time: 3.0, duration: 8.0}
      output: {dump_interval: 0.4, thermo_interval: 1.0}
    columns: {buoyancy: cell.buoyancy, solid_fraction: cell.solid_fraction}
    rows:
      - {buoyancy: 2.0, solid_fraction: 0.54}
      - {buoyancy: 2.0, solid_fraction: 0.57}
  chute2d:
    preset: chute2d-large-grains-friction-reduced
    description: tiny 2D chute pair
    overrides:
      cell: {length_d: 20.0, height_d: 10.0}
      run: {settle_time: 5.0, duration: 16.0}
      output: {dump_interval: 2.0, thermo_interval: 1.0}
    columns: {large: grains.volume_fractions.large, small: grains.volume_fractions.small}
    rows:
      - {large: 0.3, small: 0.7}
      - {large: 0.5, small: 0.5}
postprocess:
  nbins: 10
  window: 2
  annular_nr: 3
  annular_nz: 4
continuum:
  sample_times: 3
  fit_points: 12
report:
  screenshot: true
  dpi: 50
