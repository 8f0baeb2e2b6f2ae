rule calibrate:
    """kappa and the D_z law from the shear sweep; S_r from the chute; mu(I) from both."""
    input:
        shear=expand("results/measurements/{case}.json", case=ids("shear")),
        shear_fields=expand("results/fields/{case}.h5", case=ids("shear")),
        chute_fields=expand("results/fields/{case}.h5", case=ids("chute", "chute2d")),
    output:
        "results/calibration/calibration.yaml",
    log:
        "results/logs/calibration.log",
    benchmark:
        "results/benchmarks/calibration.tsv"
    conda:
        "../envs/segflow.yaml"
    params:
        chute_ids=ids("chute", "chute2d"),
        calibration_chute=config["calibration_chute"],
        paper=config["paper"],
        selected=config["parameters"],
        fit_points=config["continuum"]["fit_points"],
        steps=config["continuum"]["steps"],
    script:
        "../scripts/calibrate.py"
