"""Collect the per-case comparison errors into one table."""

import json
import sys

from segflow.h5io import write_text_atomic

sys.stderr = open(snakemake.log[0], "w")
cols = ["case", "parameters", "rms_c", "rms_c_static", "com_err", "velocity_err"]
lines = ["\t".join(cols)]
for path in snakemake.input:
    rec = json.load(open(path))
    lines.append("\t".join(str(rec[c]) if isinstance(rec[c], str) else f"{rec[c]:.4g}" for c in cols))
write_text_atomic(snakemake.output[0], "\n".join(lines) + "\n")
