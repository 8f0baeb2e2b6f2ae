"""Stand-ins for ``postprocess.uncertainty`` (combine_runs, format_value) until it lands.

Same signatures and rules: inverse-variance mean with the Birge-ratio inflation; values
rounded by the Particle Data Group's rule, no "± nan". Removed once the module is on main.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Combined:
    mean: float
    err: float
    dof: int
    birge: float
    n_runs: int
    max_weight: float
    inflated: bool


def combine_runs(values, errors) -> Combined:
    x = np.asarray(values, float).ravel()
    s = np.asarray(errors, float).ravel()
    w = 1.0 / s**2
    mean = float(np.sum(w * x) / np.sum(w))
    err = float(1.0 / math.sqrt(np.sum(w)))
    dof = x.size - 1
    birge = math.sqrt(float(np.sum(w * (x - mean) ** 2)) / dof) if dof > 0 else float("nan")
    inflated = dof > 0 and birge > 1
    return Combined(mean, err * (birge if inflated else 1.0), dof, birge, x.size,
                    float(w.max() / w.sum()), inflated)


def format_value(value, err=None, unit="", *, fixed="fixed", sig=3, pm="±") -> str:
    tail = f" {unit}" if unit else ""
    if value is None or not math.isfinite(float(value)):
        return f"{value}{tail}"
    v = float(value)
    if err is None or not math.isfinite(float(err)) or float(err) == 0:
        s = f"{v:.{sig}g}"
        return (f"{s} ({fixed})" if fixed else s) + tail
    e = abs(float(err))
    ex = math.floor(math.log10(e))
    lead = round(e / 10 ** (ex - 2))
    nsig = 2 if lead <= 354 else 1
    dec = max(nsig - 1 - ex, 0)
    return f"{round(v, dec):.{dec}f} {pm} {round(e, dec):.{dec}f}{tail}"
