"""The report's figures (matplotlib, Agg): each saved as PNG and SVG, atomically.

Inputs are the tables of ``report.tables``; nothing here computes a number the tables lack,
except the fitted lines drawn from the fits' own coefficients.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd

from ..registry import COLOURS, THEORY, TITLES  # the registry: each algorithm's colour and title
from ..results import atomic_write_bytes
from .fits import order_function
from .tables import REFERENCE_DENSITY, groups, short_key


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"figure.dpi": 110, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3,
                         "svg.hashsalt": "fluidsim", "savefig.bbox": "tight", "figure.constrained_layout.use": True})
    return plt


def _plain_n(ax, log: bool) -> None:
    """N ticks as plain numbers (16384, not 1.6e4 or 2x10^4), few enough to read."""
    from matplotlib import ticker

    if log:
        ax.xaxis.set_major_locator(ticker.LogLocator(base=4))
        ax.xaxis.set_minor_formatter(ticker.NullFormatter())
    else:
        ax.xaxis.set_major_locator(ticker.MaxNLocator(5))
    ax.xaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:,.0f}"))
    if ax.get_yscale() == "log":
        ax.yaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        ax.yaxis.set_minor_formatter(ticker.NullFormatter())


def save(fig, out: Path, stem: str) -> list[str]:
    """Write ``stem.png`` and ``stem.svg`` under ``out``; returns their names."""
    names = []
    for ext in ("png", "svg"):
        buffer = io.BytesIO()
        fig.savefig(buffer, format=ext, metadata={"Date": None} if ext == "svg" else None)
        atomic_write_bytes(out / f"{stem}.{ext}", buffer.getvalue())
        names.append(f"{stem}.{ext}")
    fig.clf()
    _pyplot().close(fig)
    return names


def _missing(value) -> bool:
    """A key this row's algorithm or scene does not have (NaN where the others set it)."""
    return isinstance(value, float) and value != value


def _label(row: dict, keys: list[str]) -> str:
    extra = [f"{k}={row[k]}" for k in keys if k not in ("algorithm", "n") and not _missing(row[k])]
    return TITLES.get(row["algorithm"], row["algorithm"]) + (f" ({', '.join(extra)})" if extra else "")


def graph(stats: pd.DataFrame, fit: dict, essay: pd.DataFrame, keys: list[str], out: Path, stem: str) -> list[str]:
    """The essay's Graph k for one algorithm: mean ms per frame against N with the trend line, its
    equation and R^2 (left); the steady median on log-log axes with the fitted exponent and its 95%
    CI against the theoretical order (right). One point per trial."""
    plt = _pyplot()
    algorithm = fit["algorithm"]
    colour = COLOURS.get(algorithm, "k")
    fig, (lin, log) = plt.subplots(1, 2, figsize=(10, 4))
    n = stats["n"].to_numpy(dtype=float)
    grid = np.linspace(n.min(), n.max(), 200)
    f = order_function(THEORY.get(algorithm, ("n", "O(n)", 1.0))[0])
    lin.scatter(n, stats["mean_ms"], color=colour, s=18, label="fluidsim trials (mean of all frames)")
    lin.plot(grid, fit["trend_a"] * f(grid) + fit["trend_b_ms"], color=colour,
             label=f"{fit['trend_equation']}, R² = {fit['trend_r2']:.3f}")
    ess = essay[essay["algorithm"] == algorithm]
    if len(ess):
        lin.plot(ess["n"], ess["essay_mean_ms"], "s--", color="0.5", mfc="none", label="essay (Java), Table 1")
    lin.set(xlabel="N (fluid parcels)", ylabel="time per frame (ms)", title="mean of all frames (the essay's statistic)")
    _plain_n(lin, log=False)
    lin.legend(fontsize=7)
    steady = stats["steady_median_ms"].fillna(stats["median_ms"]).to_numpy()
    log.loglog(n, steady, "o", color=colour, ms=4, label="fluidsim trials (steady median)")
    k, c = fit["exponent"], None
    if np.isfinite(k):
        c = np.exp(np.mean(np.log(steady)) - k * np.mean(np.log(n)))
        ci = f" [{fit['exponent_ci_low']:.2f}, {fit['exponent_ci_high']:.2f}]" if np.isfinite(fit["exponent_ci_low"]) else ""
        log.loglog(grid, c * grid ** k, color=colour, label=f"fit: N^{k:.2f}{ci} (95% CI), R² = {fit['exponent_r2']:.3f}")
        anchor_n, anchor_t = np.exp(np.mean(np.log(n))), np.exp(np.mean(np.log(steady)))
        theory = f(grid) / f(anchor_n) * anchor_t
        log.loglog(grid, theory, ":", color="k", label=f"{fit['order']} (slope {fit['theory_exponent']:.2f})")
    log.set(xlabel="N (fluid parcels)", ylabel="steady time per frame (ms)", title="log-log: empirical order")
    _plain_n(log, log=True)
    log.legend(fontsize=7)
    fig.suptitle(_label(fit, keys))
    return save(fig, out, stem)


LEGEND_INSIDE = 6
"""Lines a figure's legend holds inside its axes; more go below them, the figure taller by a row each."""


def _legend(fig, ax, size: float = 7) -> None:
    """The legend inside the axes, or below them where it has more than LEGEND_INSIDE lines (long
    labels of many lines inside would squeeze the axes to nothing)."""
    handles, labels = ax.get_legend_handles_labels()
    if len(labels) <= LEGEND_INSIDE:
        ax.legend(fontsize=size)
        return
    width, height = fig.get_size_inches()
    fig.set_size_inches(width, height + 0.17 * len(labels))
    fig.legend(handles, labels, loc="outside lower center", fontsize=6, ncol=1)


def scaling(stats: pd.DataFrame, keys: list[str], out: Path) -> list[str]:
    """Every point's steady median against N, log-log, one line per algorithm (and other keys)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for row, df in groups(stats, keys):
        med = df.groupby("n")["steady_median_ms"].median()
        ax.loglog(med.index, med.values, "o-", color=COLOURS.get(row["algorithm"]), ms=4, label=_label(row, keys))
    ax.set(xlabel="N (fluid parcels)", ylabel="steady time per frame (ms, median over trials)",
           title="Time per frame against N")
    _plain_n(ax, log=True)
    _legend(fig, ax)
    return save(fig, out, "scaling")


def warmup(frames: pd.DataFrame, essay_raw: pd.DataFrame, keys: list[str], n: int, out: Path) -> list[str]:
    """ms per frame against frame number at N = n, one line per trial, JIT time shaded (log y);
    the essay's Java trials (Tables 2-5) dashed where it measured the same N."""
    plt = _pyplot()
    points = frames[frames["n"] == n]
    panels = list(groups(points, keys))
    cols = min(2, len(panels)) or 1
    rows = (len(panels) + cols - 1) // cols or 1
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.4 * rows), squeeze=False)
    for ax, (row, df) in zip(axes.flat, panels):
        colour = COLOURS.get(row["algorithm"], "k")
        for k, (_, trial) in enumerate(df.sort_values("frame").groupby(["source", "run", "trial"], sort=True)):
            x = trial["frame"].to_numpy()
            ax.semilogy(x, trial["ms"], "o-", color=colour, ms=3, alpha=0.6 + 0.4 / (k + 1),
                        label="fluidsim trials" if k == 0 else None)
            jit = trial["jit_ns"].to_numpy() / 1e6
            ax.bar(x, np.where(jit > 0, jit, np.nan), width=0.6, color=colour, alpha=0.15,
                   label="JIT (compile or cache load)" if k == 0 else None)
        java = essay_raw[(essay_raw["algorithm"] == row["algorithm"]) & (essay_raw["n"] == n)]
        for k, (_, trial) in enumerate(java.groupby("trial")):
            ax.semilogy(trial["frame"], trial["ms"], "--", color="0.5", lw=1, label="essay (Java)" if k == 0 else None)
        ax.set(xlabel="frame", ylabel="time per frame (ms)", title=_label(row, keys))
        from matplotlib import ticker

        ax.xaxis.set_major_locator(ticker.MaxNLocator(integer=True))
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    fig.suptitle(f"Warm-up at N = {n}")
    return save(fig, out, "warmup")


def stages(table: pd.DataFrame, keys: list[str], n: int, out: Path) -> list[str]:
    """Stacked bars: median steady ms of each stage, one bar per point at N = n."""
    plt = _pyplot()
    table = table[table["n"] == n]
    labels, bars = [], []
    for row, df in groups(table, keys):
        labels.append("\n".join([row["algorithm"], *[f"{k}={v}" for k, v in row.items() if k != "algorithm"]]))
        bars.append(dict(zip(df["stage"], df["median_ms"])))
    names = list(dict.fromkeys(stage for bar in bars for stage in bar))
    cmap = plt.get_cmap("tab20")
    fig, (absolute, share) = plt.subplots(1, 2, figsize=(max(7, 2.4 * len(labels) + 3), 4.2))
    totals = np.array([sum(bar.values()) for bar in bars])
    bottom, bottom_share = np.zeros(len(labels)), np.zeros(len(labels))
    for j, stage in enumerate(names):
        heights = np.array([bar.get(stage, 0.0) for bar in bars])
        absolute.bar(labels, heights, bottom=bottom, color=cmap(j % 20), label=stage)
        fraction = np.divide(heights, totals, out=np.zeros_like(heights), where=totals > 0)
        share.bar(labels, 100 * fraction, bottom=bottom_share, color=cmap(j % 20))
        bottom += heights
        bottom_share += 100 * fraction
    absolute.set(ylabel="median steady time (ms)", title=f"Time per stage at N = {n}")
    share.set(ylabel="share of the frame's stages (%)", title="Each algorithm's frame, as shares")
    if names:  # a set whose frames recorded no stage times has nothing to name
        absolute.legend(fontsize=7, loc="upper left")
    return save(fig, out, "stages")


def memory(table: pd.DataFrame, keys: list[str], out: Path) -> list[str]:
    """State bytes per live parcel against N, one line per algorithm."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    for row, df in groups(table, keys):
        df = df.sort_values("n")
        ax.semilogx(df["n"], df["bytes_per_parcel"], "o-", color=COLOURS.get(row["algorithm"]), ms=4,
                    label=_label(row, keys))
    ax.set(xlabel="N (fluid parcels)", ylabel="state bytes per live parcel", title="Memory per parcel")
    _plain_n(ax, log=True)
    _legend(fig, ax)
    return save(fig, out, "memory")


def jit_modes(warm: pd.DataFrame, out: Path, keys: list[str] | None = None) -> list[str]:
    """First-frame and steady ms of each JIT mode, per point but its JIT mode (algorithm and N, and
    any other key: the results folder where those differ) (log y)."""
    plt = _pyplot()
    warm = warm[warm["source"] == "fluidsim"]
    by = [k for k in (keys or ["algorithm", "n"]) if k != "jit"]
    points = list(warm.groupby(by, sort=True, dropna=False))
    modes = [m for m in ("off", "cold", "cached", "warm") if m in set(warm["jit"])]
    fig, axes = plt.subplots(1, len(points), figsize=(3.4 * len(points) + 1, 3.6), squeeze=False)
    for ax, (point, df) in zip(axes.flat, points):
        point = dict(zip(by, point if isinstance(point, tuple) else (point,)))
        algorithm, n = point["algorithm"], point["n"]
        df = df.groupby("jit").first().reindex(modes)
        x = np.arange(len(modes))
        ax.bar(x - 0.2, df["first_frame_ms"], 0.4, label="frame 1", color=COLOURS.get(algorithm), alpha=0.5)
        ax.bar(x + 0.2, df["steady_median_ms"], 0.4, label="steady median", color=COLOURS.get(algorithm))
        ax.set_yscale("log")
        ax.set_xticks(x, modes)
        extra = "".join(f", {v}" for k, v in point.items() if k not in ("algorithm", "n"))
        ax.set(title=f"{algorithm}, N = {n}{extra}", ylabel="time per frame (ms)")
        ax.legend(fontsize=7)
    return save(fig, out, "jit_modes")


def trade(table: pd.DataFrame, keys: list[str], out: Path) -> list[str]:
    """ms per frame against error, log-log, one panel per algorithm (and per metric, where the
    trade has several: one per reference run), the Pareto frontier drawn."""
    plt = _pyplot()
    panels = list(table.groupby(["algorithm", "metric"], sort=False))
    several = table["metric"].nunique() > 1
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.6), squeeze=False)
    settings = [k for k in keys if k != "algorithm"]  # n too: the particle count is one of SPH's knobs
    for ax, ((algorithm, metric), points) in zip(axes.flat, panels):
        colour = COLOURS.get(algorithm, "k")
        ax.loglog(points["steady_median_ms"], points["error"], "o", color=colour, alpha=0.5, label="settings")
        front = points[points["pareto"]].sort_values("steady_median_ms")
        ax.loglog(front["steady_median_ms"], front["error"], "-o", color=colour, label="Pareto frontier")
        varying = [k for k in settings if front[k].nunique() > 1] or settings[:1]
        for k, row in enumerate(front.itertuples(index=False)):
            values = dict(zip(points.columns, row))
            label = "\n".join(f"{short_key(key)}={values[key]}" for key in varying)
            ax.annotate(label, (values["steady_median_ms"], values["error"]), fontsize=6,
                        xytext=(6, 10 + 24 * (k % 2)), textcoords="offset points",
                        arrowprops={"arrowstyle": "-", "color": "0.6", "lw": 0.5})
        from matplotlib import ticker

        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(ticker.NullFormatter())
        ax.set(xlabel="steady time per frame (ms)", ylabel=f"error ({metric})",
               title=f"{TITLES.get(algorithm, algorithm)}: speed against accuracy"
                     + (f"\nagainst {_reference_name(metric)}" if several else ""))
        ax.legend(fontsize=7)
    return save(fig, out, "trade")


def _reference_name(metric: str) -> str:
    """The reference a trade metric compares with: ``reference_converged_l2_density`` ->
    "the reference 'converged'"; a published metric's own name otherwise."""
    found = REFERENCE_DENSITY.fullmatch(metric)
    if found is None:
        return metric
    return f"the reference {found.group(1)[1:]!r}" if found.group(1) else "the reference"


def across(table: pd.DataFrame, budgets, bounds, out: Path, stem: str = "across") -> list[str]:
    """Every algorithm's points in one log-log panel, ms per frame against error, with the
    frontier across algorithms, the frame budgets (vertical) and the error bounds (horizontal)."""
    plt = _pyplot()
    from matplotlib import ticker

    fig, ax = plt.subplots(figsize=(8.5, 5.6))
    for algorithm, points in table.groupby("algorithm"):
        ax.loglog(points["steady_median_ms"], points["error"], "o", color=COLOURS.get(algorithm, "k"), alpha=0.7,
                  label=TITLES.get(algorithm, algorithm))
    front = table[table["frontier"]].sort_values("steady_median_ms")
    ax.step(front["steady_median_ms"], front["error"], "-", where="post", color="k", lw=1.2,
            label="frontier across algorithms")
    for budget in budgets:
        ax.axvline(budget, color="0.5", ls="--", lw=0.8)
        ax.annotate(f"{budget:.3g} ms ({1000 / budget:.0f} fps)", (budget, 1.0), xycoords=("data", "axes fraction"),
                    fontsize=7, rotation=90, va="top", ha="right", color="0.4")
    for bound in bounds:
        ax.axhline(bound, color="0.7", ls=":", lw=0.8)
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(ticker.NullFormatter())
    ax.set(xlabel="steady time per frame (ms)", ylabel=f"error ({table['metric'].iloc[0]})",
           title="Which algorithm for a given accuracy"
                 + (f" on {', '.join(sorted(set(table['scene'])))}" if "scene" in table.columns else ""))
    ax.legend(fontsize=8)
    return save(fig, out, stem)


def validation(profiles: pd.DataFrame, fronts: pd.DataFrame, out: Path) -> list[str]:
    """Computed profiles over the published data they are checked against: one panel per
    profile of profiles.csv (e.g. the cavity's centreline velocities over Ghia et al.'s points)
    and, where runs recorded a surge front, Z against the run's T over Martin & Moyce's (gate-corrected,
    filled, at each run's gate_shift; raw, open) and Koshizuka & Oka's (raw). One line per run."""
    from ..metrics import GATE_CORRECTED, surge_data

    plt = _pyplot()
    panels = list(profiles.groupby("profile", sort=True)) if len(profiles) else []
    count = len(panels) + (1 if len(fronts) else 0)
    fig, axes = plt.subplots(1, count, figsize=(5.2 * count, 4.4), squeeze=False)
    for ax, (profile, rows) in zip(axes.flat, panels):
        first = rows.drop_duplicates("position").sort_values("position")
        ax.plot(first["position"], first["published"], "ks", ms=4, mfc="none", label="published (Ghia et al. 1982)")
        for (source, run), mine in rows.groupby(["source", "run"], sort=False):
            trial = mine[mine["trial"] == mine["trial"].min()].sort_values("position")
            ax.plot(trial["position"], trial["value"], "-", lw=1, label=run)
        ax.set(xlabel="position along the line (box lengths)", ylabel="velocity (lid speeds)", title=profile)
        ax.legend(fontsize=6)
    if len(fronts):
        ax = axes.flat[count - 1]
        right = max(3.5, float(fronts["surge_T"].max()))
        shifts = sorted(set(fronts["gate_shift"].dropna())) if "gate_shift" in fronts.columns else []
        labels = {"martin_moyce": ("s", "Martin & Moyce (1952), a = 2.25 in"),
                  "martin_moyce_small": ("^", "Martin & Moyce (1952), a = 1.125 in")}
        corrected = [shift for shift in shifts if shift > 0]
        for shift in corrected:  # a gate correction draws the experiment at T - shift in the run's T
            for name in GATE_CORRECTED:
                marker, label = labels[name]
                t, z = surge_data(name)
                keep = (t - shift >= 0) & (t - shift <= right)
                ax.plot(t[keep] - shift, z[keep], "k" + marker, ms=4, label=f"{label}, corrected (T - {shift:g})")
        for name in GATE_CORRECTED[:1] if corrected else GATE_CORRECTED:  # the raw comparison beside it
            marker, label = labels[name]
            t, z = surge_data(name)
            ax.plot(t[t <= right], z[t <= right], marker, color="0.6" if corrected else "k", ms=4, mfc="none",
                    label=f"{label}, raw")
        t, z = surge_data("koshizuka_oka")
        ax.plot(t[t <= right], z[t <= right], "o", color="0.35", ms=4, mfc="none", label="Koshizuka & Oka (1996), raw")
        for (source, run), mine in fronts.groupby(["source", "run"], sort=False):
            trial = mine[mine["trial"] == mine["trial"].min()].sort_values("surge_T")
            ax.plot(trial["surge_T"], trial["surge_Z"], "-", lw=1, label=run)
        ax.set(xlabel="T = t sqrt(2g / a)", ylabel="Z = surge front / a", title="dam break: surge front",
               xlim=(0, right))
        ax.legend(fontsize=6)
    return save(fig, out, "validation")
