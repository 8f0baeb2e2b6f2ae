# Validation: the source papers' claims against this campaign's runs.


rule validate:
    """Validation rows: each source paper's claim against this campaign's runs (claims.json)."""
    input:
        measurements=expand("results/measurements/{case}.json", case=list(CASES)),
        fields=expand("results/fields/{case}.h5", case=list(CASES)),
        comparisons=expand(
            "results/comparison/{case}.json", case=ids("chute", "annular")
        ),
        continuum=expand("results/continuum/{case}.h5", case=ids("annular")),
        dem=expand("results/dem/{case}", case=list(CASES)),
    output:
        claims="results/validation/claims.json",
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
    script:
        "../scripts/validate.py"
