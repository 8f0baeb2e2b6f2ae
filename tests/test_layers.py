"""The project's import layers: no module imports one above its layer, and no import circle.

Every import counts, the ones inside functions too (they are for start-up time only and may
not hide a circle); imports under ``if TYPE_CHECKING:`` are annotations, not imports. A new
module must be placed in :data:`LAYERS` (docs/architecture.md says what each layer holds).
"""

from __future__ import annotations

import ast
import re
import sys
from fnmatch import fnmatch
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("segflow", "postprocess", "continuum")

#: bottom to top; a module may import its own layer and the ones below it
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("ground", ("segflow", "segflow.lazy", "segflow.schema", "segflow.safeio",
                "segflow.provenance", "segflow.h5io", "segflow.packing", "segflow.cells",
                "segflow.cells.*", "segflow.engines", "segflow.engines.*", "segflow.case",
                "segflow.contract", "segflow.fields_spec", "segflow.presets", "segflow.cost")),
    ("analysis", ("postprocess", "postprocess.*", "continuum", "continuum.*")),
    ("top", ("segflow.render", "segflow.run", "segflow.run.*", "segflow.lock",
             "segflow.parallel", "segflow.watchdog", "segflow.campaign", "segflow.cli",
             "segflow.__main__")),
)


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = f
    return out


def imports(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """Project modules ``name`` imports (function-local ones too, TYPE_CHECKING ones not)."""
    tree = ast.parse(path.read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for sub in node.body for n in ast.walk(sub)}

    def resolve(mod: str) -> str | None:
        while mod and mod not in known:
            mod = mod.rpartition(".")[0]
        return mod or None

    out: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join([*base, node.module] if node.module else base)
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod
                       for a in node.names]
        else:
            continue
        out |= {t for t in map(resolve, targets) if t and t != name}
    return out


def layer_of(name: str) -> int:
    for k, (_, patterns) in enumerate(LAYERS):
        if any(fnmatch(name, p) for p in patterns):
            return k
    raise AssertionError(f"module {name} is in no layer of tests/test_layers.py:LAYERS")


def graph() -> dict[str, set[str]]:
    known = modules()
    return {m: imports(m, p, known) for m, p in known.items()}


def test_every_module_has_a_layer_and_imports_nothing_above_it():
    wrong = [f"{m} ({LAYERS[layer_of(m)][0]}) imports {t} ({LAYERS[layer_of(t)][0]})"
             for m, targets in graph().items() for t in sorted(targets)
             if layer_of(t) > layer_of(m)]
    assert not wrong, "\n".join(wrong)


def test_no_import_circle():
    g = graph()
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for t in sorted(g[m]):
            if state.get(t) == 1:
                cycles.append([*stack[stack.index(t):], t])
            elif t not in state:
                visit(t, [*stack, t])
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m, [m])
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_a_circle_and_an_upward_import_are_found(tmp_path, monkeypatch):
    """The checks can fail: two modules importing each other, and ground importing the top."""
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "segflow" / "case.py").write_text("def f():\n    from segflow.cli import x\n")
    (tmp_path / "segflow" / "cli.py").write_text("from segflow.case import f\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    g = graph()
    assert g["segflow.case"] == {"segflow.cli"} and g["segflow.cli"] == {"segflow.case"}
    with pytest.raises(AssertionError,
                       match=re.escape("segflow.case -> segflow.cli -> segflow.case")):
        test_no_import_circle()
    with pytest.raises(AssertionError,
                       match=re.escape("segflow.case (ground) imports segflow.cli (top)")):
        test_every_module_has_a_layer_and_imports_nothing_above_it()
