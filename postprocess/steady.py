"""Where a time series becomes steady, and whether it does at all.

:func:`detect_steady` takes one observable of a run (kinetic energy, flow rate, alpha(t), a
shear stress) sampled at times ``t`` and returns a :class:`SteadyState`:

1. **Start of the steady part** by MSER-5 (White 1997, "An effective truncation heuristic for
   bias reduction in simulation output"; the batch-means variant of White, Cobb & Spratt 2000):
   the series is cut into batches of 5 samples, and the truncation ``d`` (at most half the
   batches) minimising

   .. math::

       \\mathrm{MSER}(d) = \\frac{1}{(n-d)^2}\\sum_{j>d} (\\bar y_j - \\bar y_{(d)})^2

   marks where the initial transient stops biasing the mean.
2. **Steady test on that window**: a straight line through the window; its slope error is
   the least-squares error times ``sqrt(tau_int)`` of the residuals
   (:func:`postprocess.uncertainty.fit_correlated`). Steady when ``|slope| <= n_sigma *
   slope_err`` (the drift across the window is within its noise), optionally also when the
   drift is below ``rel_tol`` of the mean, and the window holds at least ``min_independent``
   correlation times.
3. **Verdict**: ``steady``; ``accelerating`` when the last quarter's slope is positive and
   significantly larger than the third quarter's, which rises too (growth without bound, e.g.
   a chute above the steady angle range); otherwise ``not steady`` (a decay, however sharp,
   is a flow slowing down or arresting, not one accelerating).

The window's mean and error come from :func:`postprocess.uncertainty.block_average` (block
length from the measured autocorrelation time). MSER minimises the mean-squared error, so the
tail of a transient left inside the window can bias the mean by up to about one standard
error (measured on exponential relaxations into AR(1) noise: 87 % of the means within two
errors of the truth, 95 % within three).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from postprocess.uncertainty import block_average, fit_correlated, format_value

__all__ = ["VERDICTS", "SteadyState", "detect_steady", "mser_truncation", "read_thermo",
           "steady_window"]

#: the verdicts :func:`detect_steady` returns
VERDICTS = ("steady", "not steady", "accelerating")


@dataclass(frozen=True)
class SteadyState:
    """Result of :func:`detect_steady` for one observable.

    ``steady`` is ``verdict == "steady"``. ``t_start``/``index_start`` is where the steady
    window begins (the MSER truncation; also reported when the window failed the test, so a
    report can show what was tried), ``t_end`` its end. ``mean ± mean_err`` over the window
    (block average), ``slope ± slope_err`` (observable per unit time) and ``drift =
    slope (t_end - t_start)``; ``tau`` the correlation time of the window in samples,
    ``n_independent = n_window / tau``; ``criterion`` says in words what was tested.
    """

    observable: str
    verdict: str
    t_start: float
    index_start: int
    t_end: float
    n_window: int
    mean: float
    mean_err: float
    slope: float
    slope_err: float
    drift: float
    tau: float
    n_independent: float
    criterion: str

    @property
    def steady(self) -> bool:
        return self.verdict == "steady"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (``steady`` included)."""
        return asdict(self) | {"steady": self.steady}

    def __str__(self) -> str:
        return (f"{self.observable or 'series'}: {self.verdict} from t = {self.t_start:.4g}"
                f" (mean {format_value(self.mean, self.mean_err)}, slope "
                f"{format_value(self.slope, self.slope_err)})")


def _validate(t: ArrayLike, y: ArrayLike, min_len: int) -> tuple[np.ndarray, np.ndarray]:
    ta = np.asarray(t, dtype=float).ravel()
    ya = np.asarray(y, dtype=float).ravel()
    if ta.shape != ya.shape:
        raise ValueError(f"detect_steady: t has {ta.size} samples but the series {ya.size}")
    if ta.size < min_len:
        raise ValueError(f"detect_steady: {ta.size} samples; need at least {min_len} "
                         "(5 batches of 5 for MSER-5 and a window of >= 10)")
    bad = ~(np.isfinite(ta) & np.isfinite(ya))
    if np.any(bad):
        raise ValueError(f"detect_steady: {int(bad.sum())} non-finite samples (first at index "
                         f"{int(np.flatnonzero(bad)[0])})")
    if np.any(np.diff(ta) <= 0):
        raise ValueError("detect_steady: t must increase strictly")
    return ta, ya


def mser_truncation(y: ArrayLike, *, batch: int = 5, max_fraction: float = 0.5) -> int:
    """Index of the first sample after the MSER-``batch`` truncation point of ``y (N,)``.

    Batches of ``batch`` samples; the truncation is searched over the first ``max_fraction``
    of the batches (White 1997 recommends at most half: beyond that the rule picks noise).
    """
    a = np.asarray(y, dtype=float).ravel()
    nb = a.size // batch
    if nb < 4:
        raise ValueError(f"mser_truncation: {a.size} samples make {nb} batches of {batch}; "
                         "need at least 4")
    b = a[: nb * batch].reshape(nb, batch).mean(1)
    # suffix sums give mean and sum of squares of b[d:] for every d in O(n)
    rs = np.cumsum(b[::-1])[::-1]
    rs2 = np.cumsum((b * b)[::-1])[::-1]
    cnt = nb - np.arange(nb)
    ss = rs2 - rs * rs / cnt
    dmax = max(1, int(max_fraction * nb))
    mser = ss[:dmax] / cnt[:dmax] ** 2
    return int(np.argmin(mser)) * batch


def detect_steady(t: ArrayLike, y: ArrayLike, *, observable: str = "", n_sigma: float = 3.0,
                  min_independent: float = 10.0, rel_tol: float | None = None,
                  max_start_fraction: float = 0.5, batch: int = 5) -> SteadyState:
    """Find the steady window of ``y (N,)`` sampled at increasing times ``t (N,)``.

    See the module docstring for the three steps. ``n_sigma``: the slope test's threshold
    (3: a stationary series is called drifting in well under 1 % of cases);
    ``min_independent``: least number of correlation times the window must span;
    ``rel_tol`` (optional): a drift across the window smaller than ``rel_tol |mean|`` passes
    even when it is statistically resolved; ``max_start_fraction``: the latest start MSER may
    choose, as a fraction of the run. Raises ``ValueError`` for fewer than 25 samples,
    non-finite samples or non-increasing ``t``.
    """
    ta, ya = _validate(t, y, 5 * batch)
    n = ta.size
    i0 = mser_truncation(ya, batch=batch, max_fraction=max_start_fraction)
    i0 = min(i0, n - 10)
    tw, yw = ta[i0:], ya[i0:]
    tm = float(tw.mean())
    fit = fit_correlated(lambda x, a, b: a + b * (x - tm), tw, yw,
                         p0=[float(yw.mean()), 0.0], names=["a", "slope"], linear=True)
    slope, slope_err = fit["slope"]
    span = float(tw[-1] - tw[0])
    ba = block_average(yw)
    tau = ba.tau if math.isfinite(ba.tau) else float(n)
    n_ind = yw.size / max(tau, 1.0)
    resolved = abs(slope) > n_sigma * slope_err
    small = rel_tol is not None and abs(slope) * span <= rel_tol * abs(ba.mean)
    long_enough = n_ind >= min_independent
    steady = long_enough and (not resolved or small)
    text = (f"MSER-{batch} start at t = {ta[i0]:.4g} (of {ta[0]:.4g}..{ta[-1]:.4g}); slope over "
            f"the window {slope:.3g} +- {slope_err:.2g} per time, steady if |slope| <= "
            f"{n_sigma:g} sigma" + (f" or drift <= {rel_tol:g} |mean|" if rel_tol else "")
            + f"; window spans {n_ind:.3g} correlation times (need {min_independent:g})")
    verdict = "steady" if steady else "not steady"
    if not steady:
        q = n // 4
        if q >= 10:
            s3 = _slope(ta[n - 2 * q:n - q], ya[n - 2 * q:n - q])
            s4 = _slope(ta[n - q:], ya[n - q:])
            if (s3[0] > 0 and s4[0] > n_sigma * s4[1]
                    and s4[0] - s3[0] > n_sigma * math.hypot(s3[1], s4[1])):
                verdict = "accelerating"
                text += (f"; accelerating: slope of the last quarter {s4[0]:.3g} +- {s4[1]:.2g}"
                         f" exceeds the third quarter's {s3[0]:.3g} +- {s3[1]:.2g}")
        if not long_enough:
            text += "; window too short for its correlation time"
    return SteadyState(observable, verdict, float(ta[i0]), int(i0), float(ta[-1]), int(yw.size),
                       ba.mean, ba.err, float(slope), float(slope_err), float(slope * span),
                       float(tau), float(n_ind), text)


def steady_window(t: ArrayLike, y: ArrayLike, *, observable: str = "",
                  **kwargs: Any) -> SteadyState:
    """:func:`detect_steady` that never refuses a short run: with fewer samples than it needs
    (``5 batch``) the whole run is the window and the verdict is ``not steady`` with the
    reason in ``criterion``; the mean and error are still given when there are >= 4 samples.
    Non-finite samples are dropped first (a truncated run's last frame)."""
    ta = np.asarray(t, dtype=float).ravel()
    ya = np.asarray(y, dtype=float).ravel()
    if ta.shape != ya.shape:
        raise ValueError(f"steady_window: t has {ta.size} samples but the series {ya.size}")
    ok = np.isfinite(ta) & np.isfinite(ya)
    ta, ya = ta[ok], ya[ok]
    need = 5 * int(kwargs.get("batch", 5))
    if ta.size >= need:
        return detect_steady(ta, ya, observable=observable, **kwargs)
    if ta.size == 0:
        raise ValueError(f"steady_window: no finite samples of {observable or 'the series'}")
    mean, err, tau = (float(np.mean(ya)), float("nan"), float("nan"))
    if ya.size >= 4:
        ba = block_average(ya)
        mean, err, tau = ba.mean, ba.err, ba.tau
    return SteadyState(observable, "not steady", float(ta[0]), 0, float(ta[-1]), int(ta.size),
                       mean, err, float("nan"), float("nan"), float("nan"), tau,
                       float(ta.size / tau) if tau == tau else float("nan"),
                       f"{ta.size} samples: too few to test for a steady state (need {need}); "
                       "the whole run is used")


def _slope(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    tm = float(t.mean())
    f = fit_correlated(lambda x, a, b: a + b * (x - tm), t, y, p0=[float(y.mean()), 0.0],
                       names=["a", "b"], linear=True)
    return f["b"]


def read_thermo(case_dir: str | Path, column: str = "ke", *, stage: int = -1
                ) -> tuple[np.ndarray, np.ndarray]:
    """``(t, values)`` of one column of a case folder's ``thermo.tsv`` for one stage.

    The table (tab separated, header ``step time atoms ke ...``) holds every stage of the run
    (pouring or compression, then production), each starting again at step 0; ``stage``
    picks one (default ``-1``: the last, i.e. production). Within a stage a step written
    twice (a resumed run appends from its checkpoint) keeps its last row.
    """
    path = Path(case_dir) / "thermo.tsv"
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    if not lines:
        raise ValueError(f"{path}: empty thermo table")
    head = lines[0].lstrip("#").split()
    if column not in head or "time" not in head or "step" not in head:
        raise KeyError(f"{path}: column {column!r} not in the header {head}")
    ci, ti, si = head.index(column), head.index("time"), head.index("step")
    stages: list[dict[int, tuple[float, float]]] = []
    for ln in lines[1:]:
        parts = ln.split()
        if ln.startswith("#") or parts[0] == "step":
            continue
        step = int(float(parts[si]))
        if not stages or (step == 0 and any(k > 0 for k in stages[-1])):
            stages.append({})
        stages[-1][step] = (float(parts[ti]), float(parts[ci]))
    if not stages:
        raise ValueError(f"{path}: no rows")
    try:
        rows = stages[stage]
    except IndexError:
        raise ValueError(f"{path}: stage {stage} requested, the table has {len(stages)}") from None
    steps = sorted(rows)
    return (np.array([rows[k][0] for k in steps]), np.array([rows[k][1] for k in steps]))
