"""Minimal LAMMPS text-dump reading for the engine tests (the project reader is postprocess)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def frames(path: str | Path) -> list[dict[str, np.ndarray]]:
    """All frames of a ``dump custom`` file: column name -> array, plus 'step' and 'box'."""
    out = []
    lines = Path(path).read_text().splitlines()
    i = 0
    while i < len(lines):
        assert lines[i].startswith("ITEM: TIMESTEP"), lines[i]
        step = int(lines[i + 1])
        n = int(lines[i + 3])
        box = np.array([[float(v) for v in lines[i + 5 + k].split()] for k in range(3)])
        cols = lines[i + 8].split()[2:]
        data = np.array([ln.split() for ln in lines[i + 9: i + 9 + n]], dtype=float)
        data = data.reshape(n, len(cols))
        frame = {c: data[:, k] for k, c in enumerate(cols)}
        frame["step"] = step
        frame["box"] = box
        out.append(frame)
        i += 9 + n
    return out
