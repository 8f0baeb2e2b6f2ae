# Validation campaign: the runs behind the validation table (README, "Validation campaign"),
# as large and long as 2 cores allow in about two hours:
#   make validation          (= snakemake --configfile config/validation.yaml --cores 2)
# Every case reruns from scratch in its own results folder (results/ of the working directory).
# Claims that need more than this get their paper-scale runs in config/paper.yaml.
campaign: validation
parameters: calibrated
# the 3D calibration: the mu = 0.4 grains at three slopes (two seeds each), so that mu(I) from
# one point per run has three inertial numbers; each run is predicted from the other five
calibration_chute:
  - chute3d/angle_deg~23.0_friction~0.4_seed~11
  - chute3d/angle_deg~25.0_friction~0.4_seed~11
  - chute3d/angle_deg~27.0_friction~0.4_seed~11
# the 2D cases take their own segregation rate, fitted on the larger fraction at the
# lower slope (two seeds, each predicted from the other); the other 2D chutes are predicted
# out of sample (the validation table
# reports the calibration runs as fits, never as agreement)
calibration_chute_2d: chute2d/large~0.45_small~0.55_angle_deg~23.0_seed~21

cases:
  annular:
    preset: annular-coupled-ngf-reduced
    description: annular shear cell with gravity (R_i = 5 d, R_o = 10 d, H = 6 d), mixed start; large grains should gather at the top near the inner wall
    # 400 sqrt(d/g) (about 30 turns of the inner wall): the top's inner-outer difference
    # grows by a few hundredths over the run, so its error needs the windows of a long run
    overrides:
      run: {settle_time: 12.0, duration: 400.0}
      output: {dump_interval: 4.0, thermo_interval: 0.5}

sweeps:
  shear:
    preset: shear-bancroft-johnson-2021-reduced
    description: Bancroft & Johnson 2021 buoyancy cell in the paper's 12 d box, phi_r = 0.5; three solid fractions (I from ~0.4 to ~0.04) at two scaled buoyancies B-tilde = b (Phi_c - Phi)^(7/4) in 1e-3..1e-2
    # the paper's box (section 2: 12 d periodic cube, ~1,850 grains at Phi = 0.56); 60 strains
    # after 6 of settling: five times the grains of the 7 d box give each strain about the
    # statistics of five 7 d strains
    overrides:
      cell: {box_d: 12.0}
      run: {settle_time: 6.0, duration: 60.0}
      output: {dump_interval: 1.0}
    # near jamming (Phi = 0.58, p ~ 1/(Phi_c - Phi)^2) the grains are made 10x stiffer so that
    # kn/(p d) stays in the hundreds (the time step follows the contact time: 3.2x the steps);
    # at that cost (2.2e9 atom-steps a run, a fifth of the campaign) Phi = 0.58 has one buoyancy
    columns: {buoyancy: cell.buoyancy, solid_fraction: cell.solid_fraction, kn: contact.kn}
    rows:
      - {buoyancy: 0.26, solid_fraction: 0.525, kn: 200000.0}
      - {buoyancy: 0.78, solid_fraction: 0.525, kn: 200000.0}
      - {buoyancy: 1.1, solid_fraction: 0.56, kn: 200000.0}
      - {buoyancy: 3.3, solid_fraction: 0.56, kn: 200000.0}
      - {buoyancy: 35.0, solid_fraction: 0.58, kn: 2000000.0}
  shear_rising:
    preset: shear-bancroft-johnson-2021-reduced
    description: Bancroft & Johnson 2021 buoyancy cell (12 d box) at Phi = 0.56 with a quarter and three quarters of the grains rising (kappa should not change)
    overrides:
      cell: {solid_fraction: 0.56, buoyancy: 2.2, box_d: 12.0}
      run: {settle_time: 6.0, duration: 60.0}
      output: {dump_interval: 1.0}
    columns: {large: grains.volume_fractions.large, small: grains.volume_fractions.small}
    rows:
      - {large: 0.25, small: 0.75}
      - {large: 0.75, small: 0.25}
  chute3d:
    preset: chute-dem-segregation-reduced
    description: LIGGGHTS chute study set-up (Hertz, E = 5 MPa, d_l/d_s = 2) from a layered start (large below small), 16 x 8 x 16 d_s; three slopes at mu = 0.4 and two frictions at 25 deg, both inside the study's mu = 0.1-0.5
    # run in chunks of 8 s (354 sqrt(d/g)) until the large grains' centre of mass is steady
    # (run.steady, observable com_large), at most 16 s: the kinetic energy of these beds is
    # steady long before their segregation is
    overrides:
      cell: {length_d: 16.0, width_d: 8.0, height_d: 16.0, initial: layered}
      run: {settle_time: 0.5, duration: 8.0, steady: {observable: com_large, max_duration: 16.0}}
      output: {dump_interval: 0.1}
    # two seeds of every set-up (replicas: placement, sizes, velocities); the calibration pair
    # is predicted leave-one-out, each from the other
    columns: {angle_deg: cell.angle_deg, friction: contact.friction, seed: run.seed}
    rows:
      - {angle_deg: 23.0, friction: 0.4, seed: 11}
      - {angle_deg: 23.0, friction: 0.4, seed: 12}
      - {angle_deg: 25.0, friction: 0.4, seed: 11}
      - {angle_deg: 25.0, friction: 0.4, seed: 12}
      - {angle_deg: 27.0, friction: 0.4, seed: 11}
      # the replica at 27 deg takes seed 13: seed 12 was stopped by the overlap watchdog
      # (0.104 d_small against its 0.1 limit, t = 3.4 s of 16) before it had produced a window
      - {angle_deg: 27.0, friction: 0.4, seed: 13}
      - {angle_deg: 25.0, friction: 0.2, seed: 11}
      - {angle_deg: 25.0, friction: 0.2, seed: 12}
  chute2d:
    preset: chute2d-large-grains-friction-reduced
    description: 2D chute of disks (d_L/d_S = 2, 8 % spread, mu = 0.5, e = 0.25), 40 x 30 d_S, two large fractions at three slopes each inside the study's 22-26 deg (its mu_s estimator is one point per run, mu = tan theta, so an affine mu(I) fit per fraction needs three slopes)
    # chunks of 100 sqrt(d/g) until the large disks' centre of mass is steady, at most 300
    overrides:
      cell: {length_d: 40.0, height_d: 30.0}
      run: {settle_time: 10.0, duration: 100.0, steady: {observable: com_large, max_duration: 300.0}}
      output: {dump_interval: 2.0, thermo_interval: 0.5}
    columns:
      large: grains.volume_fractions.large
      small: grains.volume_fractions.small
      angle_deg: cell.angle_deg
      seed: run.seed
    # a second seed for the calibration set-up and one judged set-up of each fraction
    rows:
      - {large: 0.15, small: 0.85, angle_deg: 23.0, seed: 21}
      - {large: 0.15, small: 0.85, angle_deg: 24.5, seed: 21}
      - {large: 0.15, small: 0.85, angle_deg: 24.5, seed: 22}
      - {large: 0.15, small: 0.85, angle_deg: 26.0, seed: 21}
      - {large: 0.45, small: 0.55, angle_deg: 23.0, seed: 21}
      - {large: 0.45, small: 0.55, angle_deg: 23.0, seed: 22}
      - {large: 0.45, small: 0.55, angle_deg: 24.5, seed: 21}
      - {large: 0.45, small: 0.55, angle_deg: 26.0, seed: 21}
      - {large: 0.45, small: 0.55, angle_deg: 26.0, seed: 22}
  split_bottom:
    preset: split-bottom-reduced
    description: split-bottom cell (Fenistein & van Hecke 2003), R = 20 d, R_s = 14 d, three fill heights H/R_s = 0.36, 0.46, 0.57 (inside the centre law's H/R_s <= 0.6), d_l/d_s = 1.5 mixed start, R Omega / sqrt(g d) = 1; surface band centre and width against the paper's laws and the coupled NGF model, large grains into the band
    # the largest cell whose three heights cost at most 0.4 core-hours together
    # (benchmarks/paper_bill.py); 100 sqrt(d/g) is 0.8 turns of the wall: the band forms
    # within a small fraction of a turn, the segregation row says what a longer run would need
    # (a second chunk of 100 at H = 8 d reaches overlaps of 0.102 d_small at t = 143, beyond the
    # watchdog's 0.1: a longer run of this cell needs stiffer grains, ~3x the steps)
    overrides:
      cell: {radius_d: 20.0, split_radius_d: 14.0}
      run: {settle_time: 10.0, duration: 100.0}
      output: {dump_interval: 2.0, thermo_interval: 0.5}
    columns: {height_d: cell.height_d}
    rows:
      - {height_d: 5.0}
      - {height_d: 6.5}
      - {height_d: 8.0}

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

validation:
  n_track: 20

report:
  screenshot: true
