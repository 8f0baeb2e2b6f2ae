rule render_case:
    """Validated case description (preset + overrides merged) as YAML (in-process: no job start-up)."""
    output:
        "results/cases/{case}.yaml",
    log:
        "results/logs/render/{case}.log",
    localrule: True
    params:
        case=case_dict,
    run:
        write_case_yaml(params.case, output[0], log[0])


rule dem:
    """Render and run one case with its DEM engine; the folder appears only when the run finished."""
    input:
        "results/cases/{case}.yaml",
    output:
        directory("results/dem/{case}"),
    log:
        "results/logs/dem/{case}.log",
    benchmark:
        "results/benchmarks/dem/{case}.tsv"
    conda:
        "../envs/segflow.yaml"
    threads: dem_tasks
    resources:
        tasks=dem_tasks,
        cpus_per_task=1,
        mpi=dem_mpi,
        runtime=dem_runtime,
        mem_mb=dem_mem_mb,
    script:
        "../scripts/run_dem.py"
