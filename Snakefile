"""segflow campaign: render -> DEM -> fields -> calibration -> continuum -> comparison -> report."""

from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/dem.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/calibration.smk"
include: "workflow/rules/continuum.smk"
include: "workflow/rules/report.smk"


report: "workflow/report/workflow.rst"


wildcard_constraints:
    case=r"[A-Za-z0-9_.~/-]+",


rule all:
    input:
        "results/report/report.html",
        "results/report/screenshot.json",
    default_target: True
