"""Trend lines of time per frame against N: the essay's (with equation and R^2) and a power law.

Each algorithm has a theoretical order; the trend line is the least-squares fit of
``t = a * f(N) + b`` for that order's ``f``, as the essay drew one trend line per graph. The
power law ``t = c * N^k`` is fitted on log-log axes, and ``k``'s confidence interval uses
Student's t with ``m - 2`` degrees of freedom for ``m`` points (computed here: no scipy).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..registry import THEORY  # algorithm -> (f's name, the order, its log-log slope; None for n log n)


def order_function(name: str):
    return {"n": lambda n: n, "n log n": lambda n: n * np.log2(n), "n^2": lambda n: n * n}[name]


def theoretical_slope(algorithm: str, n: np.ndarray) -> float:
    """The log-log slope of the algorithm's order over the measured range of N."""
    f, _, slope = THEORY.get(algorithm, ("n", "O(n)", 1.0))
    if slope is not None:
        return slope
    lo, hi = float(np.min(n)), float(np.max(n))
    if hi <= lo:
        return 1.0 + 1.0 / math.log(lo)
    fn = order_function(f)
    return float(np.log(fn(hi) / fn(lo)) / np.log(hi / lo))


# -- Student's t, from the regularised incomplete beta function (Numerical Recipes' betacf) ------

def _betacf(a: float, b: float, x: float) -> float:
    tiny, qab, qap, qam = 1e-300, a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        m2 = 2 * m
        for aa in (m * (b - m) * x / ((qam + m2) * (a + m2)), -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))):
            d = 1.0 + aa * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + aa / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def _betainc(a: float, b: float, x: float) -> float:
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def t_cdf(t: float, df: float) -> float:
    """P(T <= t) for Student's t with ``df`` degrees of freedom."""
    tail = 0.5 * _betainc(df / 2.0, 0.5, df / (df + t * t))
    return 1.0 - tail if t > 0 else tail


def t_quantile(p: float, df: float) -> float:
    """The ``p`` quantile of Student's t (bisection on the CDF, to 1e-12)."""
    if not 0.0 < p < 1.0 or df <= 0:
        raise ValueError("t_quantile needs 0 < p < 1 and df > 0")
    if p < 0.5:
        return -t_quantile(1.0 - p, df)
    lo, hi = 0.0, 1.0
    while t_cdf(hi, df) < p:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if t_cdf(mid, df) < p else (lo, mid)
        if hi - lo < 1e-12:
            break
    return 0.5 * (lo + hi)


# -- fits ---------------------------------------------------------------------------------------

@dataclass
class Fit:
    slope: float
    intercept: float
    r2: float
    points: int
    stderr: float = math.nan
    ci_low: float = math.nan
    ci_high: float = math.nan


def linear_fit(x: np.ndarray, y: np.ndarray, confidence: float = 0.95) -> Fit:
    """Least squares ``y = slope * x + intercept``, its R^2, and the slope's confidence interval."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    m = x.size
    if m < 2 or np.ptp(x) == 0:
        return Fit(math.nan, math.nan, math.nan, m)
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (slope * x + intercept)
    ss_res, ss_tot = float(residual @ residual), float(((y - y.mean()) ** 2).sum())
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    fit = Fit(float(slope), float(intercept), r2, m)
    if m > 2:
        fit.stderr = math.sqrt(ss_res / (m - 2) / float(((x - x.mean()) ** 2).sum()))
        half = t_quantile(0.5 + confidence / 2.0, m - 2) * fit.stderr
        fit.ci_low, fit.ci_high = fit.slope - half, fit.slope + half
    return fit


def trend_line(algorithm: str, n: np.ndarray, ms: np.ndarray) -> tuple[Fit, str]:
    """The essay-style trend line ``ms = a f(N) + b`` for the algorithm's order, and its equation."""
    f = THEORY.get(algorithm, ("n", "O(n)", 1.0))[0]
    fit = linear_fit(order_function(f)(np.asarray(n, dtype=float)), ms)
    if not np.isfinite(fit.slope):
        return fit, ""
    term = {"n": "N", "n log n": "N log2 N", "n^2": "N^2"}[f]
    sign = "+" if fit.intercept >= 0 else "-"
    return fit, f"t = {fit.slope:.4g} {term} {sign} {abs(fit.intercept):.4g} ms"


def power_law(n: np.ndarray, ms: np.ndarray) -> Fit:
    """``log ms = k log N + c``: k (the empirical order) with its 95% confidence interval."""
    n, ms = np.asarray(n, dtype=float), np.asarray(ms, dtype=float)
    keep = (n > 0) & (ms > 0) & np.isfinite(ms)
    return linear_fit(np.log(n[keep]), np.log(ms[keep]))
