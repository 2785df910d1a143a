"""The figures the README and docs/config.md state, each asserted at the settings it names.

A headline figure read from a committed run (the essay's table) must be the figure that run's
files give. An accuracy figure is re-measured at its own settings and held within 1.2x of the
figure stated (so a 1.5x regression fails), and where the figure compares two settings, the
order between them is asserted too. Speed figures live in benchmarks/ (`make bench`), never in
a timed test; docs/testing.md lists which test holds which figure.
"""
import re

import numpy as np
import pandas as pd
import pytest

from fluidsim.config import validate
from fluidsim.metrics import cavity_error
from fluidsim.runner.frames import build_solver
from fluidsim.registry import SCENES

from .conftest import ROOT
from .helpers import dam_break_frames, vortex_error_at_t1

SLACK = 1.2
"""A re-measured error may exceed its stated figure by at most this factor (rounding across CPUs
and compilers moves these figures by well under 1%; a 1.5x regression fails)."""


def _readme_section(title: str) -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index(f"## {title}")
    end = text.find("\n## ", start + 3)
    return text[start:end if end > 0 else None]


def _number(text: str) -> float:
    return float(text.replace(",", "").replace("×", "").strip())


# -- the README's essay table: the committed run's own figures ------------------------------------
def test_the_readme_essay_table_is_what_results_essay_gives():
    """Each cell of the README's table at N = 16,384 equals results/essay's Table 1 and warm-up
    table to the digits printed, and the CPU the README names is the one meta.json recorded."""
    import json

    section = _readme_section("What it measured")
    folder = ROOT / "results" / "essay"
    table1 = pd.read_csv(folder / "table1.csv").set_index(["algorithm", "n"])
    warmup = pd.read_csv(folder / "warmup.csv")
    warmup = warmup[warmup["source"] == "fluidsim"].set_index(["algorithm", "n"])
    meta = json.loads((folder / "meta.json").read_text())
    cpu = re.search(r"@ ([0-9.]+GHz)", meta["cpu_model"]).group(1)
    assert f"{meta['cpu_count']}-core Intel Xeon VM @ {cpu}" in section and "Xeon" in meta["cpu_model"]
    rows = re.findall(r"^\| (eulerian|quadtree|sph-brute|sph-grid) \| (.+) \|$", section, re.M)
    assert [name for name, _ in rows] == ["eulerian", "quadtree", "sph-brute", "sph-grid"]
    for name, cells in rows:
        essay, mean, steady, speedup, first = (c.strip() for c in cells.split("|"))
        first_ms, share = re.fullmatch(r"([\d,]+) \(([\d.]+)%\)", first).groups()
        row, jit = table1.loc[(name, 16384)], warmup.loc[(name, 16384)]
        assert _number(essay) == row["essay_mean_ms"]
        assert _number(mean) == pytest.approx(row["mean_ms"], abs=0.5)
        assert _number(steady) == pytest.approx(row["steady_mean_ms"], rel=5e-3)
        assert _number(speedup) == pytest.approx(row["steady_speedup"], abs=0.05)
        assert _number(first_ms) == pytest.approx(row["first_frame_ms"], abs=0.5)
        assert float(share) == pytest.approx(100 * jit["jit_share"], abs=0.05)


def _within(measured: float, figure: float) -> bool:
    """A re-measured figure agrees with the one stated: within SLACK either way."""
    return figure / SLACK <= measured <= figure * SLACK


# -- the lid-driven cavity at Re = 100, 128^2 (docs/config.md's eulerian rows) -------------------
CAVITY_ESSAY = {"linear_solver": "gauss-seidel", "iterations": 10, "ordering": "lexicographic", "schedule": "plain",
                "warm_start": False, "advection": "linear"}
CAVITY_FIGURES = {
    # (setting, figure): what each row of docs/config.md's defaults table states (benchmarks/bench_cavity.py)
    "defaults": ({}, 0.0070),  # multigrid, 1 cycle, warm, red-black, MacCormack
    "multigrid, Stam's back-trace": ({"advection": "linear"}, 0.0057),
    "multigrid, Stam's back-trace, lexicographic": ({"advection": "linear", "ordering": "lexicographic"}, 0.0066),
    "multigrid, Stam's back-trace, 2 cycles": ({"advection": "linear", "cycles": 2}, 0.00555),
    "10 sweeps, warm": ({**CAVITY_ESSAY, "warm_start": True}, 0.047),
    "the essay's setting": (CAVITY_ESSAY, 0.117),
}


def cavity_error_128(solver: dict) -> float:
    """Ghia's centreline RMS error of the cavity at 128^2, Re = 100, after 600 frames of dt =
    0.05 (t = 30, steady), float32 unless the setting says otherwise."""
    cfg = validate({"name": "c", "algorithm": "eulerian", "scene": "cavity", "n": 128 * 128, "dt": 0.05,
                    "solver": {"viscosity": 0.01, **solver}})
    state = build_solver(cfg, threads=1)
    for _ in range(600):
        state.step(cfg.dt)
    fields = state.export()
    return cavity_error(fields["u"], fields["v"], 100)["ghia_rms"]


@pytest.fixture(scope="module")
def cavity_errors():
    return {name: cavity_error_128(setting) for name, (setting, _) in CAVITY_FIGURES.items()}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CAVITY_FIGURES))
def test_each_cavity_figure_is_what_its_setting_gives(name, cavity_errors):
    assert _within(cavity_errors[name], CAVITY_FIGURES[name][1]), cavity_errors


@pytest.mark.slow
def test_each_cavity_setting_beats_the_one_it_was_chosen_over(cavity_errors):
    """multigrid over 10 sweeps, warm over cold, red-black over lexicographic; a second cycle buys
    under 5% (for 1.8x the time: benchmarks/bench_cavity.py times it). MacCormack, the default
    advection, chosen on the Taylor-Green vortex's exact solution, ends 0.70% off Ghia here
    against the back-trace's 0.57%: both meet issue 7's 1%, and a tabulated 129^2 solution is no
    exact one to rank them by."""
    e = cavity_errors
    mg = "multigrid, Stam's back-trace"
    assert e[mg] < e[f"{mg}, lexicographic"] < e["10 sweeps, warm"] < e["the essay's setting"]
    assert 0.95 * e[mg] < e[f"{mg}, 2 cycles"] <= e[mg]
    assert e["defaults"] < 0.01  # issue 7's target at the defaults


# -- the Taylor-Green vortex on the uniform grid, 128^2, Re = 100, t = 1 (README, docs/config.md) --
def grid_vortex_error(advection="maccormack", **solver) -> float:
    """The relative L2 velocity error at t = 1, 128^2 (helpers.vortex: CFL 0.25 at the peak speed),
    at the grids' default float32, which gives float64's figures to 0.2%."""
    return vortex_error_at_t1(128, advection, dtype="float32", **solver)["tg_l2_velocity"]


@pytest.mark.slow
def test_the_grid_vortex_figures_at_the_defaults_one_cycle():
    """MacCormack (the default) 1.29% against Stam's back-trace 8.9%, both at the defaults (one
    V-cycle a solve); with 4 V-cycles the back-trace gives 8.5% (tests/test_taylor_green.py holds
    MacCormack's 0.89% there)."""
    mac, linear = grid_vortex_error(), grid_vortex_error(advection="linear")
    converged = grid_vortex_error(advection="linear", cycles=4)
    assert _within(mac, 0.0129) and _within(linear, 0.089) and _within(converged, 0.085), (mac, linear, converged)


@pytest.mark.slow
def test_the_quadtree_vortex_figures_at_the_defaults():
    """The quadtree at its defaults (blocks of 16 here, multigrid on its levels, MacCormack) 0.879%
    against Stam's back-trace 8.49%, 128^2, float32; cell leaves 0.886%; within the issue's 1.3x
    of the uniform grid's 1.29%."""
    mac = vortex_error_at_t1(128, "maccormack", "quadtree", dtype="float32")["tg_l2_velocity"]
    linear = vortex_error_at_t1(128, "linear", "quadtree", dtype="float32")["tg_l2_velocity"]
    cells = vortex_error_at_t1(128, "maccormack", "quadtree", dtype="float32", block=1)["tg_l2_velocity"]
    assert _within(mac, 0.00879) and _within(linear, 0.0849) and _within(cells, 0.00886), (mac, linear, cells)
    assert mac < 1.3 * 0.0129


# -- the C build of the essay's frame computes the same arithmetic (README: faster than C) ---------
def test_the_essays_frame_is_the_c_builds_arithmetic(tmp_path):
    """benchmarks/c/stam.c, built as bench_eulerian builds it (-O3 -march=native), and fluidsim's
    essay frame, 5 frames from one state at 48^2: the same operations up to FMA placement, so they
    agree to rounding, measured 4e-15 to 6e-15 relative in float64 and 2e-6 to 4e-6 in float32;
    the bounds (2e-14, 1e-5; bench_eulerian.SAME_ARITHMETIC) are about 3x that, where a different
    algorithm differs in the first digits."""
    import ctypes
    import shutil
    import subprocess

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (cc) on this machine")
    for real, bound in (("double", 2e-14), ("float", 1e-5)):
        lib_path = tmp_path / f"libstam_{real}.so"
        subprocess.run([cc, "-O3", "-march=native", "-fopenmp", "-shared", "-fPIC", f"-Dreal={real}", str(ROOT / "benchmarks" / "c" / "stam.c"),
                        "-o", str(lib_path), "-lm"], check=True)
        lib = ctypes.CDLL(str(lib_path))
        lib.stam_frame.argtypes = [ctypes.c_int] + [ctypes.c_void_p] * 6 + [ctypes.c_double] * 3 + [ctypes.c_int] * 2
        lib.stam_frame.restype = None
        lib.stam_set_threads.argtypes = [ctypes.c_int]
        lib.stam_set_threads(1)
        for ordering, code in (("lexicographic", 0), ("red-black", 1)):
            cfg = validate({"name": "c", "algorithm": "eulerian", "scene": "random", "n": 48 * 48, "dt": 0.1, "seed": 0,
                            "solver": {"iterations": 10, "diffusion": 1e-4, "viscosity": 1e-4, "linear_solver": "gauss-seidel",
                                       "warm_start": False, "advection": "linear", "ordering": ordering,
                                       "dtype": "float64" if real == "double" else "float32"}})
            solver = build_solver(cfg, threads=1)
            arrays = [np.ascontiguousarray(a).copy() for a in (solver.d, solver.u, solver.v, solver.d0, solver.u0, solver.v0)]
            pointers = [a.ctypes.data_as(ctypes.c_void_p) for a in arrays]
            for _ in range(5):
                solver.step(cfg.dt)
                lib.stam_frame(48, *pointers, 1e-4, 1e-4, cfg.dt, 10, code)
            worst = max(float(np.abs(a - b).max() / np.abs(a).max()) for a, b in zip((solver.d, solver.u, solver.v), arrays))
            assert worst < bound, (real, ordering, worst)


# -- SPH on the Taylor-Green vortex, 128 particles across, t = 1 (README, docs/config.md) ---------
def particle_vortex_error(**solver) -> float:
    cfg = validate({"name": "tg", "algorithm": "sph-grid", "scene": "taylor_green", "n": 128 * 128, "dt": 0.01,
                    "solver": {"viscosity": 0.01, "substeps": "auto", **solver}})
    state = build_solver(cfg, threads=1)
    for _ in range(100):
        state.step(cfg.dt)
    metric = SCENES["taylor_green"].metrics("sph-grid")
    return metric(state.export(), 1.0, cfg.scene_params_model(), cfg.solver_params())["tg_l2_velocity"]


PARTICLE_VORTEX = {
    # setting: figure (docs/config.md's SPH rows, benchmarks/bench_taylor_green.py)
    "defaults": ({}, 0.033),  # wcsph, shifting 0.15 in 4 passes
    "one shift pass": ({"shift_passes": 1}, 0.055),
    "mueller": ({"formulation": "mueller"}, 0.27),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PARTICLE_VORTEX))
def test_each_particle_vortex_figure_is_what_its_setting_gives(name):
    setting, figure = PARTICLE_VORTEX[name]
    assert _within(particle_vortex_error(**setting), figure)


@pytest.mark.slow
def test_shifting_past_the_default_falls_off_a_cliff():
    """shifting 0.2 overshoots (the lattice disorders): 14.5% (on an Intel Xeon and an AMD EPYC
    alike), four times the default's 3.3%, why the default stops at 0.15."""
    error = particle_vortex_error(shifting=0.2)
    assert _within(error, 0.145) and error > 2 * PARTICLE_VORTEX["defaults"][1], error


# -- the dam break against Martin & Moyce (1952), 1 <= T <= 3 (docs/config.md's SPH rows) ---------
def dam_break_front_error(across: int, **solver) -> float:
    """The largest |surge-front error| against Martin & Moyce's larger column, gate-corrected (read
    at T + 0.175), over 1 <= T <= 3: 85 frames of 4 ms, substeps: auto (benchmarks/bench_dam_break.py's
    runs)."""
    import itertools

    from fluidsim.metrics import trial_summary

    rows, state = [], None
    for row, state in itertools.islice(dam_break_frames(2 * across * across, 0.004, **solver), 85):
        rows.append(row)
    assert state.is_finite()
    return trial_summary(rows)["martin_moyce_corrected_max"]


DAM_BREAK = {
    # (across, setting): figure (issue 28's corrected comparison, measured on an AMD EPYC)
    (40, "mueller"): ({"formulation": "mueller"}, 0.163),
    (80, "mueller"): ({"formulation": "mueller"}, 0.0929),
    (40, "wcsph"): ({"formulation": "wcsph"}, 0.0331),  # the default: alpha 0.1 (auto), dummy walls
    (80, "wcsph"): ({"formulation": "wcsph"}, 0.0345),
    (40, "wcsph, alpha 0.01"): ({"formulation": "wcsph", "artificial_viscosity": 0.01}, 0.0584),
    (40, "wcsph, alpha 0.05"): ({"formulation": "wcsph", "artificial_viscosity": 0.05}, 0.035),
    (40, "wcsph, alpha 0.2"): ({"formulation": "wcsph", "artificial_viscosity": 0.2}, 0.0638),
    (40, "wcsph, dynamic walls"): ({"formulation": "wcsph", "wall_particles": "dynamic"}, 0.0267),
    (80, "wcsph, dynamic walls"): ({"formulation": "wcsph", "wall_particles": "dynamic"}, 0.0496),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(DAM_BREAK), ids=[f"{a}-{name}" for a, name in DAM_BREAK])
def test_each_dam_break_figure_is_what_its_setting_gives(case):
    setting, figure = DAM_BREAK[case]
    assert _within(dam_break_front_error(case[0], **setting), figure)


# -- the quadtree on the plume against the uniform run with the same solves (README, config.md) ---
_PLUME_REFERENCES: dict = {}


def _plume_density(side: int, algorithm: str, **solver) -> np.ndarray:
    """The density after configs/plume.yaml's 100 frames at side^2 (the quadtree with
    configs/plume-quadtree.yaml's solver block, the uniform grid with the tree's solves:
    UNIFORM_AS_QUADTREE), subnormals flushed where the CPU can (the figures' runs; it changes no
    figure, only the uniform grid's time)."""
    import yaml

    from fluidsim.kernels import fpmode
    from fluidsim.algorithms.quadtree.params import UNIFORM_AS_QUADTREE

    name = "plume" if algorithm == "eulerian" else "plume-quadtree"
    config = yaml.safe_load((ROOT / "configs" / f"{name}.yaml").read_text())
    config.update(n=side * side, algorithm=algorithm)
    config["solver"] = {**config["solver"], **(UNIFORM_AS_QUADTREE if algorithm == "eulerian" else {}), **solver}
    cfg = validate(config)
    before = fpmode.set_flush(True) if fpmode.SUPPORTED else None
    try:
        state = build_solver(cfg, threads=1)
        for _ in range(cfg.frames):
            state.step(cfg.dt)
        return state.export()["density"].astype(np.float64)
    finally:
        if before is not None:
            fpmode.set_flush(before)


def plume_error(side: int, **solver) -> float:
    """Relative L2 density error of the quadtree against the uniform run (computed once per size
    in a process: the tests of one size share an xdist group)."""
    if side not in _PLUME_REFERENCES:
        _PLUME_REFERENCES[side] = _plume_density(side, "eulerian")
    reference = _PLUME_REFERENCES[side]
    tree = _plume_density(side, "quadtree", **solver)
    return float(np.linalg.norm(tree - reference) / np.linalg.norm(reference))


PLUME = {
    # (side, setting): figure (docs/config.md's quadtree rows; docs/measurements/quadtree.md)
    (1024, "velocity_tolerance 1e-3 (default)"): ({}, 0.0057),
    (1024, "velocity_tolerance 7e-3"): ({"velocity_tolerance": 0.007}, 0.044),
    (1024, "velocity_tolerance 1e-2"): ({"velocity_tolerance": 0.01}, 0.056),
    (2048, "velocity_tolerance 1e-3 (default)"): ({}, 0.043),
    (2048, "velocity_tolerance 3e-3"): ({"velocity_tolerance": 0.003}, 0.095),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", [pytest.param(case, id=f"{case[0]}-{case[1]}",
                                               marks=pytest.mark.xdist_group(f"plume-{case[0]}")) for case in PLUME])
def test_each_plume_figure_is_what_its_setting_gives(case):
    setting, figure = PLUME[case]
    assert _within(plume_error(case[0], **setting), figure)


@pytest.mark.slow
@pytest.mark.xdist_group("plume-1024")
def test_the_spread_criterion_loses_the_plume():
    """The essay's criterion (the density spread of a node's children, its thresholds) at 1024^2:
    the plume's thin filaments never meet its refine threshold, so most of the fluid is lost:
    measured 99% off the uniform run, where the activity criterion is 0.57% off."""
    error = plume_error(1024, criterion="spread")
    assert _within(error, 0.99), error


# -- the speed figures: make bench's check of its own run (benchmarks/figures.py) ----------------
def _bench_figures():
    import importlib.util

    import sys

    spec = importlib.util.spec_from_file_location("bench_figures", ROOT / "benchmarks" / "figures.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_make_bench_fails_a_speed_figure_that_regressed_on_its_own_cpu(tmp_path):
    """Speed is never timed here: `make bench` reads each documented speed figure back from its
    run's tables and exits 1 where one is over 1.5x worse than stated on the CPU that stated it;
    on another CPU it reports the figure, unjudged. Checked on tables written by hand."""
    figures = _bench_figures()
    xeon = figures.XEON
    for figure in figures.FIGURES:  # every figure names a table some benchmark writes
        assert figure.table in {"eulerian", "eulerian-threads", "quadtree_plume", "quadtree_random", "cavity",
                                "taylor_green", "workers", "quadtree_vortex", "quadtree_full"}, figure

    def write(ratio_128, speedup):
        with open(tmp_path / "eulerian.csv", "w") as handle:
            handle.write("ordering,schedule,side,cold_ratio,cold_ms\n"
                         f"lexicographic,wavefront,128,{ratio_128},1.0\nlexicographic,plain,128,2.0,2.1\n")
        with open(tmp_path / "eulerian-threads.csv", "w") as handle:
            handle.write(f"ordering,side,alternating_speedup\nlexicographic,1024,{speedup}\n")

    def verdicts(cpu):
        rows, ok = figures.check(tmp_path, cpu)
        return {r["figure"]: r["verdict"] for r in rows}, ok

    write(0.60, 1.9)  # within 1.5x of 0.53 and of 2.00
    seen, ok = verdicts(xeon)
    assert ok and seen["README: the wavefront frame at 128^2, x the C build of the plain loop"] == "holds"
    assert seen["README: the wavefront on 2 threads at 1024^2, x 1 thread"] == "holds"
    assert seen["README: the quadtree's plume speed-up at 1024^2 (flushed, cell map)"] == "not in this run"
    write(0.53 * 1.6, 1.9)  # the frame 1.6x slower than stated: fails on the Xeon
    seen, ok = verdicts(xeon)
    assert not ok and seen["README: the wavefront frame at 128^2, x the C build of the plain loop"] == "REGRESSED 1.60x"
    write(0.53, 2.0 / 1.6)  # the threads' speed-up 1.6x lower
    assert not verdicts(xeon)[1]
    seen, ok = verdicts("AMD EPYC 7B13")  # another CPU: the Xeon's figures are not judged; the EPYC's are
    assert "not judged" in seen["README: the wavefront on 2 threads at 1024^2, x 1 thread"]
    assert seen["README: the wavefront frame at 128^2, x the C build (AMD EPYC)"] == "holds" and ok
