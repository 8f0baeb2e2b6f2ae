$schema: "https://json-schema.org/draft/2020-12/schema"
title: segflow campaign configuration
description: >
  One campaign: single cases and case sweeps (tables, one row a case) built from segflow presets
  with nested overrides, how the DEM runs are launched, post-processing, calibration, continuum
  comparison and report settings. Every key has a description, units and a default. Every
  number must be finite (NaN and inf are refused by segflow.campaign.check_config, since a
  schema bound cannot see NaN) and lies within the stated physical bounds.
type: object
additionalProperties: false
$defs:
  case_overrides:
    type: object
    description: nested overrides merged into the preset (segflow.presets.merge); validated by segflow.case.load_case at start-up
    units: "-"
    default: {}
  case:
    type: object
    additionalProperties: false
    anyOf:
      - required: [preset]
      - required: [file]
    properties:
      preset:
        type: string
        description: "name of a segflow preset (segflow.presets.PRESETS); give this or 'file'"
        units: "-"
        default: chute-coupled-ngf-reduced
      file:
        type: string
        description: "a case description file (YAML or JSON, as segflow validate reads it) instead of a preset; relative to the working directory"
        units: "-"
        default: ""
      overrides:
        $ref: "#/$defs/case_overrides"
      description:
        type: string
        description: one-line description shown on the case's report page
        units: "-"
        default: ""
  sweep:
    type: object
    additionalProperties: false
    required: [columns]
    anyOf:
      - required: [preset]
      - required: [file]
    properties:
      preset:
        type: string
        description: "name of the segflow preset every row starts from; give this or 'file'"
        units: "-"
        default: shear-bancroft-johnson-2021-reduced
      file:
        type: string
        description: "a case description file every row starts from, instead of a preset"
        units: "-"
        default: ""
      overrides:
        $ref: "#/$defs/case_overrides"
      description:
        type: string
        description: one-line description of the sweep for the report
        units: "-"
        default: ""
      columns:
        type: object
        description: "table column -> dotted case key it sets, e.g. buoyancy: cell.buoyancy"
        units: "-"
        default: {}
        minProperties: 1
        additionalProperties:
          type: string
          pattern: "^[a-z_]+(\\.[a-z_]+)+$"
      table:
        type: string
        description: tab-separated table (header = the column names), one row a case; relative to the working directory
        units: "-"
        default: ""
      rows:
        type: array
        description: the table given inline instead of a file (a list of column -> value mappings)
        units: "-"
        default: []
        items:
          type: object
properties:
  campaign:
    type: string
    pattern: "^[A-Za-z0-9_.-]{1,40}$"
    description: campaign name printed in the report title
    units: "-"
    default: default
  parameters:
    type: string
    enum: [calibrated, paper]
    description: which constitutive parameters the continuum stage uses (the calibration file holds both)
    units: "-"
    default: calibrated
  engine:
    type: string
    enum: [lammps, liggghts]
    description: DEM engine of every case; a case's overrides may name another ('engine' key). LIGGGHTS runs the 3D chute and the annular cell with Hertz contacts only (README "Engines")
    units: "-"
    default: lammps
  confirm:
    type: object
    additionalProperties: false
    description: cost thresholds of the whole campaign (segflow.cost estimates, printed at start-up); above one, a run (not a dry run) needs yes = true
    units: "-"
    default: {}
    properties:
      core_hours:
        type: number
        minimum: 0
        maximum: 1000000000
        description: estimated core-hours of all DEM runs above which the campaign asks for yes
        units: h
        default: 50
      dump_gb:
        type: number
        minimum: 0
        maximum: 1000000000
        description: estimated GB of particle + contact dumps above which the campaign asks for yes
        units: GB
        default: 20
      "yes":
        type: boolean
        description: "start a campaign above the thresholds (--config confirm='{yes: true}')"
        units: "-"
        default: false
  calibration_chute:
    type: ["string", "array"]
    items: {type: string}
    minItems: 1
    description: id of the chute case whose concentration history fixes the segregation-rate coefficient S_r (and whose flow gives mu(I) a point), or a list of them (set-ups at several slopes, so that the one-point-per-run mu(I) fit has several I); the replicas of each (the same case but for run.seed) join it and each is predicted from the others (leave-one-out, docs/continuum.md)
    units: "-"
    default: chute
  calibration_chute_2d:
    type: ["string", "null"]
    description: id of a 2D chute case (disks) whose concentration history fixes S_r_2d, the segregation-rate coefficient the 2D cases use (replicas join it as for calibration_chute); null - the 2D cases use S_r
    units: "-"
    default: null
  cases:
    type: object
    description: single cases, id -> {preset | file, overrides, description}
    units: "-"
    default: {}
    propertyNames:
      pattern: "^[A-Za-z0-9_-]{1,32}$"
    additionalProperties:
      $ref: "#/$defs/case"
  sweeps:
    type: object
    description: case sweeps (Paramspace tables), id -> {preset | file, overrides, columns, table | rows}
    units: "-"
    default: {}
    propertyNames:
      pattern: "^[A-Za-z0-9_-]{1,32}$"
    additionalProperties:
      $ref: "#/$defs/sweep"
  mpi:
    type: object
    additionalProperties: false
    description: how DEM jobs are launched and sized
    units: "-"
    default: {}
    properties:
      launcher:
        type: string
        enum: [mpirun, srun, mpiexec]
        description: MPI launcher for DEM jobs with more than one task (mpirun is the mpich wheel's; profiles/slurm sets srun); a 1-task job runs LAMMPS without a launcher and is no MPI job for the scheduler
        units: "-"
        default: mpirun
      launcher_args:
        type: array
        items:
          type: string
          pattern: "^--?[A-Za-z][A-Za-z0-9_-]*(=[A-Za-z0-9_.,:/+-]+)?$"
        description: options placed after the launcher, e.g. [--mpi=pmi2] for srun (the mpich wheel needs PMI-2; SLURM's default MpiDefault=none starts independent serial copies, which the driver refuses)
        units: "-"
        default: []
      max_tasks:
        type: integer
        minimum: 1
        maximum: 4096
        description: upper bound on MPI tasks of one DEM job
        units: tasks
        default: 1
      atoms_per_task:
        type: integer
        minimum: 100
        maximum: 10000000
        description: grains per MPI task used to size a DEM job (tasks = ceil(n_flowing / atoms_per_task))
        units: grains
        default: 5000
      atom_steps_per_second:
        type: number
        exclusiveMinimum: 0
        maximum: 1.0e+12
        description: throughput of one rank, for the runtime request (runtime = steps * grains / (rate * tasks) * safety)
        units: grain-steps / s
        default: 2000000.0
      min_runtime:
        type: integer
        minimum: 1
        maximum: 1000000
        description: shortest DEM time limit requested (attempt 1; later attempts multiply it by retry_runtime_factor)
        units: min
        default: 5
      retry_runtime_factor:
        type: number
        minimum: 1
        maximum: 100
        description: "growth of the DEM time limit per resubmission: attempt n of a job (after a time-limit kill; it resumes from its checkpoint) asks retry_runtime_factor ** (n - 1) times the attempt-1 limit, rounded up to whole minutes; 2 doubles it, 1 keeps it"
        units: "1"
        default: 2.0
      max_runtime:
        type: integer
        minimum: 1
        maximum: 10000000
        description: "longest DEM time limit requested, the partition's limit (a run longer than that is a chain of resubmissions, each resuming from the last checkpoint: --retries must cover it)"
        units: min
        default: 10000000
      runtime_safety:
        type: number
        minimum: 1
        maximum: 1000
        description: factor on the estimated DEM runtime for the scheduler request
        units: "1"
        default: 3.0
      mem_mb_per_kgrain:
        type: number
        exclusiveMinimum: 0
        maximum: 1.0e+6
        description: memory request per thousand grains (on top of job_overhead_mb and mem_mb_per_task)
        units: MB
        default: 20.0
      job_overhead_mb:
        type: integer
        minimum: 0
        maximum: 1000000
        description: memory of the job itself, requested on top of LAMMPS's (a SLURM batch step runs two nested Snakemake processes, ~400 MB measured)
        units: MB
        default: 600
      mem_mb_per_task:
        type: integer
        minimum: 0
        maximum: 1000000
        description: memory of one LAMMPS rank before its grains (binary, MPI buffers; ~40 MB measured)
        units: MB
        default: 80
  postprocess:
    type: object
    additionalProperties: false
    description: coarse-graining settings (postprocess.profile_fields / annular_fields)
    units: "-"
    default: {}
    properties:
      nbins:
        type: integer
        minimum: 4
        maximum: 1000
        description: depth bins of the 1D profiles
        units: bins
        default: 16
      window:
        type: integer
        minimum: 1
        maximum: 100000
        description: frames averaged into one profile window
        units: frames
        default: 2
      kernel:
        type: string
        enum: [gaussian, lucy]
        description: coarse-graining kernel
        units: "-"
        default: gaussian
      min_phi:
        type: number
        minimum: 0
        maximum: 1
        description: bins whose time-mean solid fraction is below this fraction of the bed maximum lie outside the bed (surface, base)
        units: "1"
        default: 0.5
      annular_nr:
        type: integer
        minimum: 2
        maximum: 1000
        description: radial bins of the annular (r, z) fields
        units: bins
        default: 6
      annular_nz:
        type: integer
        minimum: 2
        maximum: 1000
        description: vertical bins of the annular (r, z) fields
        units: bins
        default: 8
      shear_blocks:
        type: integer
        minimum: 2
        maximum: 1000
        description: blocks for the shear-cell uncertainties (percolation, diffusivity)
        units: blocks
        default: 4
  continuum:
    type: object
    additionalProperties: false
    description: continuum solve settings
    units: "-"
    default: {}
    properties:
      sample_times:
        type: integer
        minimum: 2
        maximum: 20
        description: number of sample times for the profile comparison plots
        units: times
        default: 4
      fit_points:
        type: integer
        minimum: 5
        maximum: 200
        description: candidate values of S_r on the log grid used by the calibration
        units: points
        default: 13
      steps:
        type: integer
        minimum: 20
        maximum: 100000
        description: implicit (backward Euler) time steps of each 1D segregation solve over the DEM time span
        units: steps
        default: 200
  paper:
    type: object
    additionalProperties: false
    description: literature parameters, selectable with parameters = paper
    units: "-"
    default: {}
    properties:
      kappa: {type: number, exclusiveMinimum: 0, maximum: 100, description: "drag coefficient kappa (Bancroft & Johnson 2021, eq. 3.9), in (0, 100]", units: "1", default: 0.17}
      kappa_err: {type: number, minimum: 0, maximum: 100, description: "uncertainty of kappa, in [0, 100]", units: "1", default: 0.03}
      D_a: {type: number, minimum: 0, maximum: 100, description: "D_z/(d^2 gdot) = D_a I^-0.25 + D_b I^2 (Bancroft & Johnson 2021, eq. 3.18), in [0, 100]", units: "1", default: 0.0275}
      D_b: {type: number, minimum: 0, maximum: 100, description: "second coefficient of the D_z law, in [0, 100]", units: "1", default: 0.0275}
      S_r: {type: number, exclusiveMinimum: 0, maximum: 100, description: "segregation rate S = S_r d gdot (large grains up), in (0, 100]; not in the source papers: order of C_s ln(d_l/d_s) with C_s ~ 0.26 (Schlick et al. 2015), check before quoting", units: "1", default: 0.1}
      mu_s: {type: number, minimum: 0, maximum: 10, description: "static friction of mu(I) (the three-dimensional continuum model poster: coupled size segregation and flow), in [0, 10]", units: "1", default: 0.37}
      mu_2: {type: number, minimum: 0, maximum: 10, description: "limiting friction of mu(I), in [0, 10]", units: "1", default: 0.95}
      I_0: {type: number, exclusiveMinimum: 0, maximum: 100, description: "inertial-number scale of mu(I), in (0, 100]", units: "1", default: 0.58}
      A: {type: number, exclusiveMinimum: 0, maximum: 100, description: "NGF nonlocal amplitude, in (0, 100]", units: "1", default: 0.43}
  report:
    type: object
    additionalProperties: false
    description: report settings
    units: "-"
    default: {}
    properties:
      screenshot:
        type: boolean
        description: render the HTML report in headless Chromium and check the screenshot (skipped with a note when Chromium is absent)
        units: "-"
        default: true
      dpi:
        type: integer
        minimum: 40
        maximum: 300
        description: resolution of the report figures (PNG; an SVG is written beside each)
        units: dots per inch
        default: 150
  validation:
    type: object
    additionalProperties: false
    description: the validation section (one row per claim of the source papers)
    units: "-"
    default: {}
    properties:
      n_track:
        type: integer
        minimum: 2
        maximum: 1000
        description: small grains that sink most and large grains that rise most, tracked for their contact counts in each layered 3D chute
        units: grains
        default: 10
