# Validation: the source papers' claims against this campaign's runs.


rule validate:
    """Per-run records (records.json), the claims built from them (claims.json, .tsv) and
    their Markdown table (claims.md): postprocess.validation."""
    input:
        measurements=expand("results/measurements/{case}.json", case=list(CASES)),
        fields=expand("results/fields/{case}.h5", case=list(CASES)),
        comparisons=expand(
            "results/comparison/{case}.json",
            case=ids("chute", "annular", "split_bottom"),
        ),
        continuum=expand(
            "results/continuum/{case}.h5", case=ids("annular", "split_bottom")
        ),
        dem=expand("results/dem/{case}", case=list(CASES)),
    output:
        records="results/validation/records.json",
        claims="results/validation/claims.json",
        markdown="results/validation/claims.md",
        table=report(
            "results/validation/claims.tsv",
            caption="../report/validation.rst",
            category="Validation",
        ),
    log:
        "results/logs/validation.log",
    benchmark:
        "results/benchmarks/validation.tsv"
    conda:
        "../envs/segflow.yaml"
    params:
        cases={
            cid: {k: rec[k] for k in ("kind", "dimension", "case", "n_flowing")}
            for cid, rec in CASES.items()
        },
        ids=validation_ids(),
        tracked=tracked_chutes(),
        n_track=config["validation"]["n_track"],
        campaign=config["campaign"],
        records_from=f"the segflow campaign '{config['campaign']}'",
        # the continuum's calibration runs: their rows are fits, never agreement
        calibration=CALIBRATION_CHUTES,
    script:
        "../scripts/validate.py"
