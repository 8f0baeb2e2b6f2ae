rule render_case:
    """Validated case description (preset + overrides merged) as YAML."""
    output:
        "results/cases/{case}.yaml",
    log:
        "results/logs/render/{case}.log",
    benchmark:
        "results/benchmarks/render/{case}.tsv"
    localrule: True
    conda:
        "../envs/segflow.yaml"
    params:
        case=case_dict,
    script:
        "../scripts/render_case.py"


rule dem:
    """Render and run one case with LAMMPS; the folder appears only when the run finished."""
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
        mpi=config["mpi"]["launcher"],
        runtime=dem_runtime,
        mem_mb=dem_mem_mb,
    script:
        "../scripts/run_dem.py"
