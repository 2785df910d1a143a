"""Accuracy metrics computed from exported states, outside any timed frame (numpy only).

``cavity_profiles`` reads the lid-driven cavity's centreline velocities at Ghia, Ghia & Shin's
(1982) points (shipped as fluidsim/data/ghia1982_re100.csv), and ``cavity_error`` their RMS
difference, in units of the lid speed (1).
"""
from __future__ import annotations

import math
from importlib import resources

import numpy as np


def ghia_re100() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{'u': (y, u at x = 0.5), 'v': (x, v at y = 0.5)}, Ghia et al. 1982, Re = 100."""
    import csv

    with resources.files("fluidsim.data").joinpath("ghia1982_re100.csv").open() as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    out = {}
    for profile in ("u", "v"):
        pairs = sorted((float(r["position"]), float(r["velocity"])) for r in rows if r["profile"] == profile)
        out[profile] = (np.array([p for p, _ in pairs]), np.array([v for _, v in pairs]))
    return out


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


def cavity_profiles(u: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
    """The computed centreline velocities at Ghia's points (linear between cell centres; the wall
    values are 0, and 1 for u at the lid) beside Ghia's."""
    ref = ghia_re100()
    y, u_line = _centreline(u, 0, 0.0, 1.0)
    x, v_line = _centreline(v, 1, 0.0, 0.0)
    return {"u_position": ref["u"][0], "u_ghia": ref["u"][1], "u": np.interp(ref["u"][0], y, u_line),
            "v_position": ref["v"][0], "v_ghia": ref["v"][1], "v": np.interp(ref["v"][0], x, v_line)}


def cavity_error(u: np.ndarray, v: np.ndarray) -> dict[str, float]:
    """RMS of the computed minus Ghia's centreline velocities (u profile, v profile, both), lid speed 1."""
    p = cavity_profiles(u, v)
    du, dv = p["u"] - p["u_ghia"], p["v"] - p["v_ghia"]
    return {"ghia_rms_u": float(np.sqrt(np.mean(du ** 2))), "ghia_rms_v": float(np.sqrt(np.mean(dv ** 2))),
            "ghia_rms": float(np.sqrt(np.mean(np.concatenate([du, dv]) ** 2)))}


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


def martin_moyce() -> tuple[np.ndarray, np.ndarray]:
    """(T, Z) of Martin & Moyce's (1952) surge front, column height twice its width."""
    with resources.files("fluidsim.data").joinpath("martin_moyce1952.csv").open() as handle:
        data = np.loadtxt((line for line in handle if not line.startswith("#")), delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1]


def surge_front(x: np.ndarray, h: float) -> float:
    """The largest x of the fluid body: particles thrown ahead of it (a gap wider than h to the
    next one behind) are spray, not front."""
    xs = np.sort(np.asarray(x, np.float64))
    k = xs.size - 1
    while k > 0 and xs[k] - xs[k - 1] > h:
        k -= 1
    return float(xs[k])


def dam_break_front(state: dict, time: float, width: float, gravity: float, h: float) -> dict[str, float]:
    """Martin & Moyce's variables for a column of width ``width``: T = t sqrt(2 g / a), Z = front / a,
    and Z's relative error against their data at T (NaN outside the data's range)."""
    scale = np.sqrt(2.0 * gravity / width)
    T = time * scale
    Z = surge_front(state["x"], h) / width
    data_t, data_z = martin_moyce()
    error = (Z - np.interp(T, data_t, data_z)) / np.interp(T, data_t, data_z) if data_t[0] <= T <= data_t[-1] else np.nan
    return {"surge_T": float(T), "surge_Z": Z, "martin_moyce_error": float(error)}


SURGE_WINDOW = 3.0
"""The dam break's error is read over T <= 3 (issue 7's target), where the surge is a body of fluid."""


def trial_summary(frames: list[dict]) -> dict[str, float]:
    """Trial-level errors from a trial's frame rows: ``martin_moyce_rms``, the RMS of the surge
    front's relative error over the frames with T <= SURGE_WINDOW (where a dam break recorded it)."""
    errors = [row["martin_moyce_error"] for row in frames
              if "martin_moyce_error" in row and row.get("surge_T", np.inf) <= SURGE_WINDOW
              and np.isfinite(row["martin_moyce_error"])]
    return {"martin_moyce_rms": float(np.sqrt(np.mean(np.square(errors))))} if errors else {}
