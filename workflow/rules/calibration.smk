# Calibration: on every calibration chute, and without each one it predicts (roles.smk).


rule calibrate:
    """kappa and the D_z law from the shear sweep; S_r from the calibration chutes; mu(I) from both (steady windows)."""
    input:
        **_calibration_inputs(CALIBRATION_CHUTES),
    output:
        "results/calibration/calibration.yaml",
    log:
        "results/logs/calibration.log",
    benchmark:
        "results/benchmarks/calibration.tsv"
    conda:
        "../envs/segflow.yaml"
    params:
        **CALIBRATION_PARAMS,
        chute_ids=CALIBRATION_CHUTES,
        leave_out=None,
    script:
        "../scripts/calibrate.py"


rule calibrate_without:
    """The calibration fitted without one calibration chute, which it then predicts (leave-one-out)."""
    input:
        unpack(calibration_without_inputs),
    output:
        "results/calibration/without/{case}.yaml",
    log:
        "results/logs/calibration/without/{case}.log",
    benchmark:
        "results/benchmarks/calibration/without/{case}.tsv"
    wildcard_constraints:
        case="|".join(re.escape(c) for c in LEAVE_ONE_OUT) or "(?!)",
    conda:
        "../envs/segflow.yaml"
    params:
        **CALIBRATION_PARAMS,
        chute_ids=lambda w: [c for c in CALIBRATION_CHUTES if c != w.case],
        leave_out=lambda w: w.case,
    script:
        "../scripts/calibrate.py"


rule fit_radial:
    """The coupled axisymmetric model fitted on one rotating run: C_sr from its radial centroid drift, the wall slip from its first radial layer (the other rotating runs are predicted with it)."""
    input:
        dem="results/dem/{case}",
        fields="results/fields/{case}.h5",
        calibration="results/calibration/calibration.yaml",
    output:
        "results/calibration/radial/{case}.json",
    log:
        "results/logs/calibration/radial/{case}.log",
    benchmark:
        "results/benchmarks/calibration/radial/{case}.tsv"
    wildcard_constraints:
        case="|".join(re.escape(c) for c in ids(*ROTATING)) or "(?!)",
    conda:
        "../envs/segflow.yaml"
    params:
        selected=config["parameters"],
    script:
        "../scripts/fit_radial.py"
