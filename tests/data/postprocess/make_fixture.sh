#!/usr/bin/env bash
# Regenerates the tiny committed LAMMPS fixture used by tests/postprocess/test_regression.py.
# Run from the repository root:  bash tests/data/postprocess/make_fixture.sh
# then refresh the reference:   .venv/bin/python tests/data/postprocess/make_reference.py
set -euo pipefail
root="$(cd "$(dirname "$0")/../../.." && pwd)"
cd "$(dirname "$0")/shear_cell"
LD_LIBRARY_PATH="$root/.venv/lib" "$root/.venv/bin/lmp" -in in.shear_cell -log log.lammps -screen none
