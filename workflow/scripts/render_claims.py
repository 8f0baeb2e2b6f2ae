"""Regenerate a validation artefact's claims from its records and render its Markdown table.

    python workflow/scripts/render_claims.py docs/validation           # rewrite claims.*
    python workflow/scripts/render_claims.py docs/validation --check   # exit 1 if stale

FOLDER holds ``records.json`` (the per-run records a campaign's validate rule wrote); the
claims are rebuilt from it by :func:`postprocess.validation.claims_from_records`, the
function the campaign itself uses, and written with the records' provenance as
``claims.json`` and ``claims.md`` (the table the documentation includes: never typed).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from postprocess import validation as V
from segflow.h5io import write_text_atomic
from segflow.provenance import to_json


def render(folder: Path) -> tuple[str, str]:
    """``(claims.json text, claims.md text)`` regenerated from ``folder/records.json``."""
    records = folder / "records.json"
    if not records.is_file():
        raise SystemExit(f"render_claims: {records} not found: FOLDER must hold the "
                         "records.json a campaign's validate rule wrote")
    prov = json.loads(records.read_text())["provenance"]
    doc = V.claims_document(V.claims_from_records(records), prov)
    text = to_json(doc)
    return text, V.render_markdown(json.loads(text)) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--check", action="store_true",
                    help="compare with the committed claims.md instead of writing")
    a = ap.parse_args(argv)
    claims, md = render(a.folder)
    if a.check:
        old = (a.folder / "claims.md").read_text() if (a.folder / "claims.md").is_file() else ""
        if old != md:
            print(f"render_claims: {a.folder}/claims.md is stale: rerun without --check",
                  file=sys.stderr)
            return 1
        return 0
    write_text_atomic(a.folder / "claims.json", claims)
    write_text_atomic(a.folder / "claims.md", md)
    print(f"render_claims: {a.folder}/claims.json, claims.md "
          f"({len(json.loads(claims)['claims'])} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
