"""Lazy public names of a package (PEP 562): ``import postprocess`` stays cheap.

A post-processing or plotting job that needs one function should not pay for SciPy,
MDAnalysis and the coarse-graining engine at start-up (a campaign starts some thirty short
Python jobs). A package lists its public names and the submodule defining each; the first
access imports that submodule and caches the value in the package's namespace.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, table: Mapping[str, str], public: Iterable[str]
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``: ``table`` maps a public name to the module
    that defines it (the package itself for a submodule, e.g. ``{"exact": "continuum"}``)."""
    names = sorted(set(public))

    def __getattr__(name: str) -> Any:
        mod = table.get(name)
        if mod is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        if mod == package:
            value = importlib.import_module(f"{package}.{name}")
        else:
            value = getattr(importlib.import_module(mod), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(names))

    return __getattr__, __dir__
