# segflow campaign: render -> DEM -> fields -> calibration -> continuum -> comparison -> report.

import os

from snakemake.utils import min_version

min_version("9.0")


# The default campaign, unless a campaign file is given (--configfile): campaign files are
# complete, so they replace the default instead of being merged into it.
if not workflow.overwrite_configfiles:

    configfile: os.path.join(workflow.basedir, "config", "config.yaml")


include: "workflow/rules/cli_config.smk"
include: "workflow/rules/common.smk"
include: "workflow/rules/roles.smk"
include: "workflow/rules/dem.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/calibration.smk"
include: "workflow/rules/continuum.smk"
include: "workflow/rules/validation.smk"
include: "workflow/rules/report.smk"


report: "workflow/report/workflow.rst"


wildcard_constraints:
    case=r"[A-Za-z0-9_.~/-]+",


rule all:
    default_target: True
    input:
        "results/report/report.html",
        "results/report/screenshot.json",
        "results/validation/claims.json",
