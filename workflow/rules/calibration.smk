rule calibrate:
    """kappa and the D_z law from the shear sweep; S_r from the chute; mu(I) from both (steady windows)."""
    input:
        shear=expand("results/measurements/{case}.json", case=ids("shear_cell")),
        shear_fields=expand("results/fields/{case}.h5", case=ids("shear_cell")),
        chute_fields=expand("results/fields/{case}.h5", case=ids("chute")),
        chute_measurements=expand("results/measurements/{case}.json", case=ids("chute")),
    output:
        "results/calibration/calibration.yaml",
    log:
        "results/logs/calibration.log",
    benchmark:
        "results/benchmarks/calibration.tsv"
    conda:
        "../envs/segflow.yaml"
    params:
        chute_ids=ids("chute"),
        calibration_chute=config["calibration_chute"],
        calibration_chute_2d=config.get("calibration_chute_2d"),
        paper=config["paper"],
        selected=config["parameters"],
        fit_points=config["continuum"]["fit_points"],
        steps=config["continuum"]["steps"],
    script:
        "../scripts/calibrate.py"
