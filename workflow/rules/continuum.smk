rule continuum:
    """Continuum prediction started from the DEM initial state, with the selected parameters."""
    input:
        dem="results/dem/{case}",
        fields="results/fields/{case}.h5",
        calibration="results/calibration/calibration.yaml",
    output:
        "results/continuum/{case}.h5",
    log:
        "results/logs/continuum/{case}.log",
    benchmark:
        "results/benchmarks/continuum/{case}.tsv"
    conda:
        "../envs/segflow.yaml"
    params:
        cell=case_cell,
        selected=config["parameters"],
        steps=config["continuum"]["steps"],
    script:
        "../scripts/solve_continuum.py"


rule compare:
    """Errors of the continuum prediction against the DEM: concentration, centre of mass, velocity."""
    input:
        fields="results/fields/{case}.h5",
        continuum="results/continuum/{case}.h5",
    output:
        "results/comparison/{case}.json",
    log:
        "results/logs/compare/{case}.log",
    benchmark:
        "results/benchmarks/compare/{case}.tsv"
    conda:
        "../envs/segflow.yaml"
    params:
        cell=case_cell,
    script:
        "../scripts/compare.py"


rule comparison_table:
    """One row a compared case (in-process)."""
    input:
        expand("results/comparison/{case}.json", case=ids("chute", "annular")),
    output:
        report(
            "results/comparison/summary.tsv",
            caption="../report/comparison.rst",
            category="Comparison",
        ),
    log:
        "results/logs/comparison_table.log",
    localrule: True
    run:
        comparison_table(input, output[0])
