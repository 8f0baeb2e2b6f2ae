"""The rendered engine inputs of every preset match the golden files (a refactor changes no
physics): scripts and data files identical up to comments.

Golden files live in ``tests/data/rendered/<preset>/`` and are regenerated only by
``tests/data/rendered/make_golden.py`` in a commit that changes the physics on purpose.
"""

from __future__ import annotations

import difflib
import importlib.util
from pathlib import Path

import pytest

from segflow.presets import PRESETS

GOLDEN = Path(__file__).parent / "data" / "rendered"
_spec = importlib.util.spec_from_file_location("make_golden", GOLDEN / "make_golden.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)


def test_every_preset_has_golden_files():
    stored = {p.name for p in GOLDEN.iterdir() if p.is_dir() and not p.name.startswith("_")}
    assert stored == set(PRESETS), (
        f"presets without golden files: {sorted(set(PRESETS) - stored)}; golden files "
        f"without a preset: {sorted(stored - set(PRESETS))} (run make_golden.py)")


def _diff(want: str, got: str, what: str) -> str:
    lines = difflib.unified_diff(want.splitlines(), got.splitlines(), "golden", "rendered",
                                 lineterm="", n=1)
    return f"{what} differs from the golden file:\n" + "\n".join(list(lines)[:40])


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_render_matches_golden(name):
    got = golden.render(name)
    folder = GOLDEN / name
    want_script = golden.strip_comments((folder / "in.segflow").read_text(), drop_blank=True)
    got_script = golden.strip_comments(got["script"], drop_blank=True)
    assert got_script == want_script, _diff(want_script, got_script, f"{name}: in.segflow")
    if (folder / "data.init").exists():
        want = golden.normalise_data((folder / "data.init").read_text())
        have = golden.normalise_data(got["data"])
        assert have == want, _diff(want, have, f"{name}: data.init")
    else:
        sha, n_lines = (folder / "data.init.sha256").read_text().split()
        assert got["data"].count("\n") == int(n_lines), f"{name}: data.init line count"
        assert golden.digest(got["data"]) == sha, f"{name}: data.init numbers differ"
