"""Accuracy metrics computed from exported states, outside any timed frame (numpy only).

``cavity_profiles`` reads the lid-driven cavity's centreline velocities at Ghia, Ghia & Shin's
(1982) points (Tables I and II at every Reynolds number they give, shipped as
fluidsim/data/ghia1982.csv), and ``cavity_error`` their RMS difference, in units of the lid
speed (1). ``cavity_reference`` picks the table of the run's own Re, or none.
"""
from __future__ import annotations

import functools
import math
from importlib import resources

import numpy as np


GHIA_FILE = "ghia1982.csv"
GHIA_MATCH = 0.01
"""A cavity run compares with Ghia's table of a Reynolds number within this relative distance of
its own (1 / viscosity), and with no other."""


@functools.lru_cache(maxsize=1)
def _ghia_rows() -> tuple[tuple[int, str, float, float, bool], ...]:
    import csv

    with resources.files("fluidsim.data").joinpath(GHIA_FILE).open() as handle:
        rows = csv.DictReader(line for line in handle if not line.startswith("#"))
        return tuple((int(r["re"]), r["profile"], float(r["position"]), float(r["velocity"]), r["doubtful"] == "1")
                     for r in rows)


def ghia_reynolds() -> tuple[int, ...]:
    """The Reynolds numbers Ghia, Ghia & Shin (1982) tabulate, ascending."""
    return tuple(sorted({row[0] for row in _ghia_rows()}))


def ghia(re: int) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """{'u': (y, u at x = 0.5, doubtful), 'v': (x, v at y = 0.5, doubtful)} of Ghia et al. 1982
    at a tabulated ``re``, sorted by position; ``doubtful`` marks printed values known to be
    doubtful (see the data file's header), which ``cavity_error`` leaves out."""
    if re not in ghia_reynolds():
        raise ValueError(f"Ghia et al. (1982) give no table at Re = {re}; they give Re = "
                         f"{', '.join(map(str, ghia_reynolds()))}")
    out = {}
    for profile in ("u", "v"):
        rows = sorted((pos, vel, bad) for r, prof, pos, vel, bad in _ghia_rows() if r == re and prof == profile)
        out[profile] = tuple(np.array(column) for column in zip(*rows))
    return out


def ghia_table_for(reynolds: float) -> int | None:
    """The tabulated Re within GHIA_MATCH (1%) of ``reynolds``, or None: a run is never compared
    with the table of another Reynolds number."""
    for re in ghia_reynolds():
        if abs(reynolds - re) <= GHIA_MATCH * re:
            return re
    return None


def cavity_reference(viscosity: float) -> tuple[int | None, str]:
    """(tabulated Re or None, one line saying what a cavity of this viscosity is validated
    against): the lid moves at 1 in a unit box, so Re = 1 / viscosity."""
    if not viscosity > 0:
        return None, ("none: an inviscid cavity (viscosity 0) has no Reynolds number, so no Ghia et al. (1982) "
                      "table; no ghia_rms is recorded")
    reynolds = 1.0 / viscosity
    re = ghia_table_for(reynolds)
    if re is None:
        return None, (f"none: Re = {reynolds:.4g} (1 / viscosity) is not within {GHIA_MATCH:.0%} of a Ghia et al. "
                      f"(1982) table (Re = {', '.join(map(str, ghia_reynolds()))}); no ghia_rms is recorded")
    return re, f"Ghia et al. (1982), Re = {re}"


def _centreline(field: np.ndarray, axis: int, wall_low: float, wall_high: float):
    """A cell-centred (side, side) field on the line through the box's centre, as (positions,
    values) from wall to wall: the centre line's two middle rows/columns averaged, the walls added."""
    side = field.shape[0]
    line = field[:, side // 2 - 1:side // 2 + 1].mean(axis=1) if axis == 0 else \
        field[side // 2 - 1:side // 2 + 1, :].mean(axis=0)
    if side % 2:
        line = field[:, side // 2] if axis == 0 else field[side // 2, :]
    positions = np.concatenate([[0.0], (np.arange(side) + 0.5) / side, [1.0]])
    return positions, np.concatenate([[wall_low], line, [wall_high]])


def cavity_profiles(u: np.ndarray, v: np.ndarray, re: int) -> dict[str, np.ndarray]:
    """The computed centreline velocities at Ghia's points of Re = ``re`` (linear between cell
    centres; the wall values are 0, and 1 for u at the lid) beside Ghia's, and which of Ghia's
    values are doubtful."""
    ref = ghia(re)
    y, u_line = _centreline(u, 0, 0.0, 1.0)
    x, v_line = _centreline(v, 1, 0.0, 0.0)
    return {"u_position": ref["u"][0], "u_ghia": ref["u"][1], "u": np.interp(ref["u"][0], y, u_line),
            "u_doubtful": ref["u"][2],
            "v_position": ref["v"][0], "v_ghia": ref["v"][1], "v": np.interp(ref["v"][0], x, v_line),
            "v_doubtful": ref["v"][2]}


def cavity_error(u: np.ndarray, v: np.ndarray, re: int) -> dict[str, float]:
    """RMS of the computed minus Ghia's centreline velocities at Re = ``re`` (u profile, v
    profile, both; lid speed 1), over Ghia's points less the doubtful ones."""
    p = cavity_profiles(u, v, re)
    du = (p["u"] - p["u_ghia"])[~p["u_doubtful"]]
    dv = (p["v"] - p["v_ghia"])[~p["v_doubtful"]]
    return {"ghia_rms_u": float(np.sqrt(np.mean(du ** 2))), "ghia_rms_v": float(np.sqrt(np.mean(dv ** 2))),
            "ghia_rms": float(np.sqrt(np.mean(np.concatenate([du, dv]) ** 2)))}


def taylor_green(x: np.ndarray, y: np.ndarray, time: float, viscosity: float, speed: float = 1.0, size: float = 1.0):
    """The Taylor-Green vortex's exact velocity (u, v) at points (x, y) of the periodic box of
    side ``size`` at ``time``: u = U sin(k x) cos(k y), v = -U cos(k x) sin(k y) with k = 2 pi /
    size, decaying as exp(-2 k^2 nu t) (exp(-8 pi^2 nu t) in the unit box)."""
    k = 2.0 * math.pi / size
    decay = speed * math.exp(-2.0 * k * k * viscosity * time)
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    return decay * np.sin(k * x) * np.cos(k * y), -decay * np.cos(k * x) * np.sin(k * y)


def taylor_green_error(u: np.ndarray, v: np.ndarray, x: np.ndarray, y: np.ndarray, time: float, viscosity: float,
                       speed: float = 1.0, size: float = 1.0) -> dict[str, float]:
    """A state's velocities (u, v) at points (x, y) against the exact vortex at ``time``:
    ``tg_l2_velocity``, the relative L2 error of the velocity, and (for t > 0 and nu > 0)
    ``tg_decay_rate_error``, the relative error of the kinetic energy's mean decay rate since
    t = 0, -ln(E(t) / E(0)) / t against 2 k^2 nu x 2 (E(0) = U^2 / 4 per unit mass)."""
    ue, ve = taylor_green(x, y, time, viscosity, speed, size)
    u, v = np.asarray(u, np.float64), np.asarray(v, np.float64)
    norm = math.sqrt(float(np.sum(ue * ue + ve * ve)))
    diff = math.sqrt(float(np.sum((u - ue) ** 2 + (v - ve) ** 2)))
    out = {"tg_l2_velocity": diff / norm if norm > 0 else diff}
    k = 2.0 * math.pi / size
    rate = 4.0 * k * k * viscosity
    energy = 0.5 * float(np.mean(u * u + v * v))
    if time > 0 and rate > 0 and energy > 0:
        out["tg_decay_rate_error"] = (-math.log(energy / (0.25 * speed * speed)) / time) / rate - 1.0
    return out


def taylor_vortex_swirl(r: np.ndarray, time: float, viscosity: float, speed: float, core_radius: float) -> np.ndarray:
    """G. I. Taylor's (1918) decaying vortex's swirl u_theta(r, t) = A r / (t + t0)^2
    exp(-r^2 / (4 nu (t + t0))), written with its core radius r_c = 2 sqrt(nu t0) and its peak
    speed U at t = 0 (reached at r = r_c / sqrt 2): u_theta = U sqrt(2e) (r / r_c) s^-2
    exp(-r^2 / (r_c^2 s)) with s = (t + t0) / t0 = 1 + 4 nu t / r_c^2. With nu = 0, s = 1: the
    same profile, steady (an axisymmetric vortex is a steady Euler flow)."""
    s = 1.0 + 4.0 * viscosity * time / core_radius ** 2
    r = np.asarray(r, np.float64)
    return speed * math.sqrt(2.0 * math.e) * (r / core_radius) / s ** 2 * np.exp(-(r * r) / (core_radius ** 2 * s))


def taylor_vortex(x: np.ndarray, y: np.ndarray, time: float, viscosity: float, speed: float, core_radius: float,
                  centre: tuple[float, float] = (0.5, 0.5)):
    """Taylor's vortex's exact velocity (u, v) at points (x, y), turning anticlockwise about
    ``centre`` (taylor_vortex_swirl). An exact Navier-Stokes solution: its vorticity
    omega = (U sqrt(2e) / (r_c s^2)) (2 - 2 r^2 / (r_c^2 s)) exp(-r^2 / (r_c^2 s)) is axisymmetric,
    so advection leaves it unchanged, and it diffuses as d omega / dt = nu lap omega; its net
    circulation is zero (r u_theta -> 0 far away), and its speed falls off as a Gaussian."""
    dx = np.asarray(x, np.float64) - centre[0]
    dy = np.asarray(y, np.float64) - centre[1]
    r = np.hypot(dx, dy)
    swirl = taylor_vortex_swirl(r, time, viscosity, speed, core_radius)
    over_r = np.divide(swirl, r, out=np.zeros_like(r), where=r > 0)
    return -over_r * dy, over_r * dx


def taylor_vortex_head(x: np.ndarray, y: np.ndarray, time: float, viscosity: float, speed: float, core_radius: float,
                       centre: tuple[float, float] = (0.5, 0.5)) -> np.ndarray:
    """The vortex's pressure over density, p / rho = -C^2 a / 4 exp(-2 r^2 / a) (C = U sqrt(2e) /
    (r_c s^2), a = r_c^2 s), from dp/dr = rho u_theta^2 / r with p = 0 far away."""
    s = 1.0 + 4.0 * viscosity * time / core_radius ** 2
    a = core_radius ** 2 * s
    c = speed * math.sqrt(2.0 * math.e) / (core_radius * s * s)
    r2 = (np.asarray(x, np.float64) - centre[0]) ** 2 + (np.asarray(y, np.float64) - centre[1]) ** 2
    return -c * c * a / 4.0 * np.exp(-2.0 * r2 / a)


def taylor_vortex_error(u: np.ndarray, v: np.ndarray, x: np.ndarray, y: np.ndarray, time: float, viscosity: float,
                        speed: float, core_radius: float) -> dict[str, float]:
    """A state's velocities (u, v) at points (x, y), the whole box, against the exact vortex at
    ``time``: ``taylor_vortex_l2_velocity``, the relative L2 error of the velocity; and
    ``taylor_vortex_wall_speed``, the exact speed at the box's nearest wall or edge (r = 0.5) over
    the peak speed U: what the walls (or a periodic box's images) change of the unbounded
    solution is bounded by it."""
    ue, ve = taylor_vortex(x, y, time, viscosity, speed, core_radius)
    u, v = np.asarray(u, np.float64), np.asarray(v, np.float64)
    norm = math.sqrt(float(np.sum(ue * ue + ve * ve)))
    diff = math.sqrt(float(np.sum((u - ue) ** 2 + (v - ve) ** 2)))
    wall = float(taylor_vortex_swirl(np.asarray(0.5), time, viscosity, speed, core_radius)) / speed
    return {"taylor_vortex_l2_velocity": diff / norm if norm > 0 else diff, "taylor_vortex_wall_speed": wall}


def reference_error(state: dict[str, np.ndarray], reference: dict[str, np.ndarray]) -> dict[str, float]:
    """Relative L2 errors of a grid state's density and velocity against a reference run's, the
    reference averaged down onto the state's grid (its side a multiple of the state's)."""
    side, ref_side = state["u"].shape[0], reference["u"].shape[0]
    if ref_side % side:
        raise ValueError(f"the reference grid ({ref_side}^2) is not a multiple of this grid ({side}^2)")
    k = ref_side // side

    def down(a):
        return np.asarray(a, np.float64).reshape(side, k, side, k).mean(axis=(1, 3))

    def relative(mine, theirs):
        norm = np.linalg.norm(theirs)
        return float(np.linalg.norm(mine - theirs) / norm) if norm > 0 else float(np.linalg.norm(mine - theirs))

    velocity = relative(np.stack([state["u"], state["v"]]).astype(np.float64),
                        np.stack([down(reference["u"]), down(reference["v"])]))
    return {"reference_l2_density": relative(np.asarray(state["density"], np.float64), down(reference["density"])),
            "reference_l2_velocity": velocity}


def particle_bins(n: int, m: int) -> int:
    """Boxes per side for comparing n particles with m: about four of the fewer per box if they
    filled the box (a count's noise is 1/sqrt(count)), from 4 to 32."""
    return max(4, min(32, math.isqrt(max(min(n, m), 1) // 4)))


def particle_reference_error(state: dict[str, np.ndarray], reference: dict[str, np.ndarray], size: float,
                             bins: int | None = None) -> dict[str, float]:
    """An SPH state against a reference run's: the relative L2 difference of the share of the
    fluid in each of bins x bins boxes (any two particle counts compare; ``particle_bins`` by
    default), and, where both hold the same particles, their RMS distance in units of the box side."""
    bins = bins or particle_bins(len(state["x"]), len(reference["x"]))

    def share(x, y):
        counts, _, _ = np.histogram2d(np.asarray(y, np.float64), np.asarray(x, np.float64), bins=bins,
                                      range=[[0.0, size], [0.0, size]])
        return counts / max(len(x), 1)

    mine, theirs = share(state["x"], state["y"]), share(reference["x"], reference["y"])
    norm = np.linalg.norm(theirs)
    out = {"reference_l2_density": float(np.linalg.norm(mine - theirs) / norm) if norm > 0 else float("nan")}
    if len(state["x"]) == len(reference["x"]):
        dx = np.asarray(state["x"], np.float64) - reference["x"]
        dy = np.asarray(state["y"], np.float64) - reference["y"]
        out["reference_rms_position"] = float(np.sqrt(np.mean(dx * dx + dy * dy))) / size
    return out


SURGE_DATA = {"martin_moyce": "martin_moyce1952.csv", "martin_moyce_small": "martin_moyce1952_small.csv",
              "koshizuka_oka": "koshizuka_oka1996.csv"}
"""The shipped surge-front datasets, by the name their metrics carry: Martin & Moyce's (1952) two
columns twice as tall as wide, the larger (a = 2.25 in, the reference every dam-break target is
read against) and the smaller (a = 1.125 in, whose front runs 1-4% ahead of the larger's: the
spread of one experiment), and Koshizuka & Oka's (1996) column of the same shape (5-7% above
Martin & Moyce at T ~ 1.15, 3-6% below at T ~ 2.3: the spread between experiments)."""

GATE_CORRECTED = ("martin_moyce", "martin_moyce_small")
"""The datasets read with the gate correction (the scene's ``gate_shift``): Martin & Moyce's gate
took a finite time to clear the column, so their raw front lags an instantaneous release, and
validation suites read their curve at the simulation's T + 0.175 (Lethe's dam-break example).
Koshizuka & Oka's curve starts at its own release (T = 0, Z = 1); no correction of it is
published, so it is compared raw only."""

GATE_SHIFT = 0.175
"""The default gate correction in T = t sqrt(2 g / a) (chaos-polymtl/lethe,
examples/multiphysics/dam-break/dam-break-2d.py)."""


SURGE_ERRORS = tuple(f"{name}_{kind}" for name in SURGE_DATA for kind in ("corrected", "raw")
                     if kind == "raw" or name in GATE_CORRECTED)
"""The comparisons a dam-break frame records (``<comparison>_error``) and a trial sums up
(``<comparison>_max``; ``<comparison>_rms`` for Martin & Moyce's larger column)."""


@functools.lru_cache(maxsize=None)
def surge_data(name: str = "martin_moyce") -> tuple[np.ndarray, np.ndarray]:
    """(T, Z) of a shipped surge-front dataset (SURGE_DATA); read once per process (every
    dam-break frame reads it), as read-only arrays."""
    with resources.files("fluidsim.data").joinpath(SURGE_DATA[name]).open() as handle:
        data = np.loadtxt((line for line in handle if not line.startswith("#")), delimiter=",", skiprows=1)
    data.setflags(write=False)
    return data[:, 0], data[:, 1]


def martin_moyce(column: str = "2.25in") -> tuple[np.ndarray, np.ndarray]:
    """(T, Z) of Martin & Moyce's (1952) surge front, column height twice its width a: the
    2.25 in column or the 1.125 in one."""
    return surge_data({"2.25in": "martin_moyce", "1.125in": "martin_moyce_small"}[column])


def surge_front(x: np.ndarray, h: float) -> float:
    """The largest x of the fluid body: particles thrown ahead of it (a gap wider than h to the
    next one behind) are spray, not front."""
    xs = np.sort(np.asarray(x, np.float64))
    k = xs.size - 1
    while k > 0 and xs[k] - xs[k - 1] > h:
        k -= 1
    return float(xs[k])


def _relative_to(T: float, Z: float, data: tuple[np.ndarray, np.ndarray]) -> float:
    data_t, data_z = data
    if not data_t[0] <= T <= data_t[-1]:
        return float("nan")
    published = float(np.interp(T, data_t, data_z))
    return (Z - published) / published


def surge_errors(T: float, Z: float, shift: float = GATE_SHIFT) -> dict[str, float]:
    """Z's relative error against each dataset at the simulation's T: ``<data>_corrected_error``
    reads a gate-corrected dataset at T + shift, ``<data>_raw_error`` every dataset at T; NaN
    outside a dataset's range."""
    out = {}
    for comparison in SURGE_ERRORS:
        name, kind = comparison.rsplit("_", 1)
        out[f"{comparison}_error"] = _relative_to(T + shift if kind == "corrected" else T, Z, surge_data(name))
    return out


def dam_break_front(state: dict, time: float, width: float, gravity: float, h: float,
                    height: float | None = None, shift: float = GATE_SHIFT) -> dict[str, float]:
    """The dam break's surge front in Martin & Moyce's variables for a column of width ``width``:
    T = t sqrt(2 g / a) (the simulation's own), Z = front / a, the ``gate_shift`` its corrected
    errors used, and Z's errors against every dataset (surge_errors: corrected at T + shift, raw
    at T); with the column's initial
    ``height``, ``surge_height``: the highest particle over that height (spray included)."""
    T = float(time * np.sqrt(2.0 * gravity / width))
    Z = surge_front(state["x"], h) / width
    out = {"surge_T": T, "surge_Z": Z, "gate_shift": float(shift), **surge_errors(T, Z, shift)}
    if height is not None:
        out["surge_height"] = float(np.max(state["y"])) / height
    return out


SURGE_WINDOW = 3.0
"""The dam break's error is read over T <= 3 (issue 7's target), where the surge is a body of fluid."""

SURGE_START = 1.0
"""Pointwise bounds are read from T = 1 (issue 15's): before it the front has moved less than
half a column width, and a relative error says little."""



def trial_summary(frames: list[dict]) -> dict[str, float]:
    """Trial-level errors from a trial's frame rows where a dam break recorded them, over the
    simulation's own T: for each comparison (SURGE_ERRORS), ``<comparison>_max``, the largest
    |error| over SURGE_START <= T <= SURGE_WINDOW (read pointwise: an RMS can hide one bad frame);
    ``martin_moyce_corrected_rms`` and ``martin_moyce_raw_rms``, the RMS over T <= SURGE_WINDOW;
    and ``max_height_ratio`` (the highest particle over the column's initial height)."""
    def window(key, start):
        return [row[key] for row in frames if key in row and start <= row.get("surge_T", np.inf) <= SURGE_WINDOW
                and np.isfinite(row[key])]

    out = {}
    for comparison in SURGE_ERRORS:
        values = window(f"{comparison}_error", SURGE_START)
        if values:
            out[f"{comparison}_max"] = float(np.max(np.abs(values)))
    for comparison in ("martin_moyce_corrected", "martin_moyce_raw"):
        errors = window(f"{comparison}_error", -np.inf)
        if errors:
            out[f"{comparison}_rms"] = float(np.sqrt(np.mean(np.square(errors))))
    heights = window("surge_height", SURGE_START)
    if heights:
        out["max_height_ratio"] = float(np.max(heights))
    return out
