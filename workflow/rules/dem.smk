rule render_case:
    """Validated case description (preset + overrides merged) as YAML."""
    output:
        "results/cases/{case}.yaml",
    params:
        case=case_dict,
    log:
        "results/logs/render/{case}.log",
    localrule: True
    script:
        "../scripts/render_case.py"


rule dem:
    """Render and run one case with LAMMPS; the folder appears only when the run finished."""
    input:
        "results/cases/{case}.yaml",
    output:
        directory("results/dem/{case}"),
    threads: dem_tasks
    resources:
        tasks=dem_tasks,
        cpus_per_task=1,
        mpi=config["mpi"]["launcher"],
        runtime=dem_runtime,
        mem_mb=dem_mem_mb,
    log:
        "results/logs/dem/{case}.log",
    benchmark:
        "results/benchmarks/dem/{case}.tsv"
    script:
        "../scripts/run_dem.py"
