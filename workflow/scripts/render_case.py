"""Write the validated case description (glue over segflow.case)."""

import sys

import yaml

from segflow.case import case_to_dict, load_case
from segflow.h5io import write_text_atomic

sys.stderr = open(snakemake.log[0], "w")
case = load_case(snakemake.params.case)
write_text_atomic(snakemake.output[0], yaml.safe_dump(case_to_dict(case), sort_keys=False))
print(f"rendered {case.name}", file=sys.stderr)
