rule fields:
    """Coarse-grained HDF5 fields and the case's measurements (alpha(t), drag, diffusivity)."""
    input:
        "results/dem/{case}",
    output:
        fields="results/fields/{case}.h5",
        measurements="results/measurements/{case}.json",
    log:
        "results/logs/fields/{case}.log",
    benchmark:
        "results/benchmarks/fields/{case}.tsv"
    conda:
        "../envs/segflow.yaml"
    params:
        cell=case_cell,
        settings=config["postprocess"],
    script:
        "../scripts/coarse_grain.py"
