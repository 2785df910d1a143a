"""`fluidsim report`: every table and figure is there, and its numbers are frames.csv's."""
import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from fluidsim.cli import app
from fluidsim.report.fits import linear_fit, power_law, t_quantile, trend_line
from fluidsim.report.tables import essay_raw, frames_to_steady
from fluidsim.results import load_state

from .helpers import invoke, runner, timed_set

SWEEP = {"name": "rep", "scene": "random", "frames": 4, "trials": 2, "seed": 0, "jit": "cached",
         "sweep": {"cases": [{"algorithm": "eulerian", "dt": 0.1, "solver": {"iterations": 4}},
                             {"algorithm": "sph-grid", "dt": 1e-4, "solver": {"substeps": 1}}],
                   "n": [64, 256, 1024]}}

FIGURES = ["graph_eulerian", "graph_sph-grid", "scaling", "warmup", "stages", "memory"]

TABLES = ["table1", "fits", "raw", "warmup", "stages", "memory"]


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    path = tmp / "sweep.yaml"
    path.write_text(yaml.safe_dump(SWEEP, sort_keys=False))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FLUIDSIM_CACHE_DIR", str(tmp / "cache"))
        result = runner.invoke(app, ["sweep", str(path), "--out", str(tmp / "out"), "--no-progress"])
    assert result.exit_code == 0, result.output
    report = runner.invoke(app, ["report", str(tmp / "out"), "--out", str(tmp / "report"), "--n", "256",
                                 "--pyperf", str(tmp / "report" / "frames.json")])
    assert report.exit_code == 0, report.output
    frames = pd.read_csv(tmp / "out" / "frames.csv")
    frames["ms"] = frames["time_ns"] / 1e6
    return tmp / "out", tmp / "report", frames, pd.read_csv(tmp / "out" / "runs.csv")


def test_the_report_has_every_section_table_and_figure(swept):
    _, report, _, _ = swept
    text = (report / "report.md").read_text()
    for heading in ("## Table 1", "## Graphs 1-4", "### Graph 1", "### Graph 2", "## Tables 2-5: raw time per frame at N = 256",
                    "## The JIT question", "## Time per stage at N = 256", "## Memory per parcel", "## Machine"):
        assert heading in text, heading
    for name in TABLES:
        assert (report / f"{name}.csv").is_file() and f"{name}.csv" in text
    for name in FIGURES:
        for ext in ("png", "svg"):
            path = report / f"{name}.{ext}"
            assert path.is_file() and path.stat().st_size > 1000 and f"({name}.{ext})" in text
        assert (report / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Failed trials" not in text and "Missing trials" not in text
    meta = json.loads((swept[0] / "meta.json").read_text())
    assert meta["cpu_model"] in text and meta["numba"] in text


def test_table1_equals_frames(swept):
    _, report, frames, runs = swept
    table = pd.read_csv(report / "table1.csv")
    assert len(table) == 6
    for row in table.itertuples():
        df = frames[(frames["algorithm"] == row.algorithm) & (frames["n"] == row.n)]
        assert row.trials == 2 and row.failed == 0
        assert row.mean_ms == pytest.approx(df["ms"].mean()) and row.median_ms == pytest.approx(df["ms"].median())
        assert row.steady_mean_ms == pytest.approx(df.loc[~df["warmup"], "ms"].mean())
        assert row.first_frame_ms == pytest.approx(df.loc[df["frame"] == 1, "ms"].mean())
        assert row.frame_rate_hz == pytest.approx(1000 / row.mean_ms)
        assert row.compile_ms == pytest.approx(df.groupby("trial")["compile_ns"].sum().mean() / 1e6)


def test_raw_tables_are_the_frames_of_each_trial(swept):
    _, report, frames, _ = swept
    raw = pd.read_csv(report / "raw.csv")
    for (algorithm, n), df in frames.groupby(["algorithm", "n"]):
        mine = raw[(raw["algorithm"] == algorithm) & (raw["n"] == n)].set_index("frame")
        for trial in (1, 2):
            expected = df[df["trial"] == trial].set_index("frame")["ms"]
            assert np.allclose(mine[f"trial_{trial}"].loc[expected.index], expected)


def test_fits_equal_those_recomputed_from_frames(swept):
    _, report, frames, _ = swept
    fits = pd.read_csv(report / "fits.csv").set_index("algorithm")
    for algorithm, df in frames.groupby("algorithm"):
        per = df.groupby(["n", "trial"])
        steady = per.apply(lambda g: g.loc[~g["warmup"], "ms"].median()).reset_index(name="ms")
        slope, _ = np.polyfit(np.log(steady["n"]), np.log(steady["ms"]), 1)
        assert fits.loc[algorithm, "exponent"] == pytest.approx(slope)
        assert fits.loc[algorithm, "exponent_ci_low"] < slope < fits.loc[algorithm, "exponent_ci_high"]
        means = per["ms"].mean().reset_index()
        a, b = np.polyfit(means["n"].astype(float), means["ms"], 1)
        assert fits.loc[algorithm, "trend_a"] == pytest.approx(a) and fits.loc[algorithm, "trend_b_ms"] == pytest.approx(b)
        assert fits.loc[algorithm, "points"] == 6 and fits.loc[algorithm, "theory_exponent"] == 1.0


def test_warmup_stages_and_memory_equal_frames(swept):
    _, report, frames, runs = swept
    warm = pd.read_csv(report / "warmup.csv")
    ours = warm[warm["source"] == "fluidsim"]
    for row in ours.itertuples():
        df = frames[(frames["algorithm"] == row.algorithm) & (frames["n"] == row.n)]
        first = df[df["frame"] == 1]
        assert row.first_frame_ms == pytest.approx(first["ms"].mean())
        assert row.jit_share == pytest.approx((first["jit_ns"] / 1e6).mean() / first["ms"].mean())
        assert row.warmup_frames == pytest.approx(df.groupby("trial")["warmup"].sum().mean())
        assert 0 < row.jit_share < 1  # cached: frame 1 loaded kernels, and computed
    assert set(warm["source"]) == {"fluidsim", "essay (Java)"}
    stages = pd.read_csv(report / "stages.csv")
    row = stages[(stages["algorithm"] == "eulerian") & (stages["n"] == 256) & (stages["stage"] == "project")].iloc[0]
    df = frames[(frames["algorithm"] == "eulerian") & (frames["n"] == 256) & ~frames["warmup"]]
    assert row["median_ms"] == pytest.approx(df["project_ns"].median() / 1e6)
    assert set(stages.loc[stages["algorithm"] == "sph-grid", "stage"]) == {"neighbours", "density", "forces", "integrate"}
    memory = pd.read_csv(report / "memory.csv")
    for row in memory.itertuples():
        mine = runs[(runs["algorithm"] == row.algorithm) & (runs["n"] == row.n)]
        assert row.state_bytes == mine["state_bytes"].median() and row.bytes_per_parcel == pytest.approx(row.state_bytes / row.n)


def test_pyperf_export_holds_steady_values_and_warmups_and_compares(swept, tmp_path):
    import pyperf

    _, report, frames, _ = swept
    suite = pyperf.BenchmarkSuite.load(str(report / "frames.json"))
    assert len(suite.get_benchmarks()) == 6
    for bench in suite.get_benchmarks():
        df = frames[frames["run"] == bench.get_name()].sort_values(["trial", "frame"])
        assert sorted(bench.get_values()) == pytest.approx(sorted(df.loc[~df["warmup"], "time_ns"] / 1e9))
        warmups = [value for run in bench.get_runs() for _, value in run.warmups]
        assert sorted(warmups) == pytest.approx(sorted(df.loc[df["warmup"], "time_ns"] / 1e9))
    out = subprocess.run([sys.executable, "-m", "pyperf", "compare_to", str(report / "frames.json"),
                          str(report / "frames.json")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr


def test_report_errors_are_one_line_exit_2(swept, tmp_path):
    out, _, _, _ = swept
    for args, message in (([tmp_path / "none"], "not a folder"), ([tmp_path], "no results here"),
                          ([out, "--n", "999"], "--n: no trial ran at n = 999")):
        result = runner.invoke(app, ["report", *map(str, args), "--out", str(tmp_path / "r")])
        assert result.exit_code == 2 and message in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


# -- the numbers behind the fits -----------------------------------------------------------------
def test_student_t_quantiles_match_the_tables():
    for df, expected in ((1, 12.7062047), (2, 4.30265273), (5, 2.57058184), (10, 2.22813885), (30, 2.04227246)):
        assert t_quantile(0.975, df) == pytest.approx(expected, abs=1e-6)
    assert t_quantile(0.025, 4) == pytest.approx(-2.77644511, abs=1e-6)
    assert t_quantile(0.975, 1e6) == pytest.approx(1.959966, abs=1e-5)


def test_fits_recover_known_laws_and_their_intervals():
    n = np.array([1024, 4096, 9216, 12544, 16384] * 3, dtype=float)
    exact = power_law(n, 3e-4 * n ** 1.5)
    assert exact.slope == pytest.approx(1.5) and exact.r2 == pytest.approx(1.0) and exact.ci_high - exact.ci_low < 1e-9
    rng = np.random.default_rng(7)
    noisy = power_law(n, 3e-4 * n ** 1.5 * np.exp(rng.normal(0, 0.05, n.size)))
    x, y = np.log(n), np.log(3e-4 * n ** 1.5 * np.exp(rng.normal(0, 0.05, n.size)))
    assert noisy.ci_low < noisy.slope < noisy.ci_high and 1.3 < noisy.slope < 1.7
    fit = linear_fit(x, y)  # the interval is slope +- t * SE with SE from the residuals
    residual = y - (fit.slope * x + fit.intercept)
    se = math.sqrt((residual @ residual) / (x.size - 2) / ((x - x.mean()) ** 2).sum())
    assert fit.ci_high - fit.slope == pytest.approx(t_quantile(0.975, x.size - 2) * se)
    trend, equation = trend_line("sph-brute", n, 2e-6 * n ** 2 + 5.0)
    assert trend.slope == pytest.approx(2e-6) and trend.intercept == pytest.approx(5.0) and "N^2" in equation


def test_frames_to_steady_reads_the_essays_tables():
    raw = essay_raw()
    table2 = raw[(raw["algorithm"] == "eulerian") & (raw["trial"] == 1)].sort_values("frame")["ms"].to_numpy()
    assert frames_to_steady(table2) == 3  # 53.8, 25.4, 12.4 ms, then within 25% of the late median (9.4 ms)
    assert frames_to_steady(np.array([5.0, 1.0, 1.0, 1.1])) == 1 and frames_to_steady(np.ones(4)) == 0


def test_report_compiles_nothing(swept, tmp_path, worker_env):
    out, _, _, _ = swept
    code = ("import sys; from fluidsim.report.build import build; "
            f"build({str(out)!r}, {str(tmp_path)!r}); assert 'numba' not in sys.modules, 'report imported numba'")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=worker_env)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "report.md").is_file()


def test_the_trade_table_marks_the_pareto_frontier_and_the_cheapest_setting_per_error():
    from fluidsim.report.tables import cheapest_table, trade_table, with_keys

    points = [(5, 1.0, 0.10), (10, 2.0, 0.05), (20, 3.0, 0.20), (40, 4.0, 0.01)]  # iterations, ms, error
    rows, runs = [], []
    for iterations, ms, error in points:
        run = f"t-{iterations}"
        runs.append({"source": ".", "run": run, "trial": 1, "algorithm": "eulerian", "n": 256,
                     "solver.iterations": iterations, "status": "ok"})
        for frame in (1, 2, 3):
            rows.append({"source": ".", "run": run, "trial": 1, "frame": frame, "algorithm": "eulerian", "n": 256,
                         "time_ns": ms * 1e6 * (50 if frame == 1 else 1), "compile_ns": 0,
                         "jit_ns": 1 if frame == 1 else 0, "warmup": frame == 1,
                         "ghia_rms": error * (3 if frame < 3 else 1)})  # the last frame's error counts
    runs = pd.DataFrame(runs)
    keys = ["algorithm", "n", "solver.iterations"]
    trade = trade_table(with_keys(pd.DataFrame(rows), runs, keys), keys)
    assert list(trade["steady_median_ms"]) == [1.0, 2.0, 3.0, 4.0]
    assert list(trade["error"]) == pytest.approx([0.10, 0.05, 0.20, 0.01])
    assert list(trade["pareto"]) == [True, True, False, True]
    cheapest = cheapest_table(trade, keys, tolerances=(0.1, 0.05, 0.02, 0.001)).set_index("error_at_most")
    assert cheapest.loc[0.05, "steady_median_ms"] == 2.0 and cheapest.loc[0.02, "setting"] == "solver.iterations=40".removeprefix("solver.")
    assert cheapest.loc[0.001, "setting"] == "none measured"


def test_validation_profiles_are_the_final_states_and_the_report_draws_them_over_the_data(tmp_path):
    """A cavity run writes its final centreline profiles beside Ghia's (profiles.csv), equal to
    those recomputed from its saved state; a dam break's surge front is in frames.csv; the report
    draws both over the published data and tabulates each trial's error."""
    from fluidsim.metrics import cavity_profiles
    from fluidsim.results import load_state

    cavity = {"name": "cav", "algorithm": "eulerian", "scene": "cavity", "n": 256, "frames": 3, "trials": 1,
              "dt": 0.05, "jit": "cached", "solver": {"viscosity": 0.01}}
    dam = {"name": "dam", "algorithm": "sph-grid", "scene": "dam_break", "n": 200, "frames": 40, "trials": 1,
           "dt": 0.004, "jit": "cached", "solver": {"substeps": "auto"}}
    for config in (cavity, dam):
        path = tmp_path / f"{config['name']}.yaml"
        path.write_text(yaml.safe_dump(config))
        result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "runs" / config["name"]),
                                     "--save-state"])
        assert result.exit_code == 0, result.output
    profiles = pd.read_csv(tmp_path / "runs" / "cav" / "profiles.csv")
    state = load_state(tmp_path / "runs" / "cav" / "state" / "cav-trial1.npz")
    expected = cavity_profiles(state["u"], state["v"], 100)
    u = profiles[profiles["profile"] == "u on the centreline"]
    assert np.allclose(u["value"], expected["u"], rtol=0, atol=1e-12)
    assert np.allclose(u["published"], expected["u_ghia"]) and len(u) == len(expected["u_position"])
    assert not (tmp_path / "runs" / "dam" / "profiles.csv").exists()
    report = runner.invoke(app, ["report", str(tmp_path / "runs"), "--out", str(tmp_path / "report")])
    assert report.exit_code == 0, report.output
    text = (tmp_path / "report" / "report.md").read_text()
    assert "## Validation against published data" in text and (tmp_path / "report" / "validation.png").stat().st_size > 10_000
    table = pd.read_csv(tmp_path / "report" / "validation.csv").set_index("run")
    frames = pd.read_csv(tmp_path / "runs" / "cav" / "frames.csv")
    assert table.loc["cav", "ghia_rms"] == pytest.approx(frames["ghia_rms"].iloc[-1])
    runs = pd.read_csv(tmp_path / "runs" / "dam" / "runs.csv")
    for column in ("martin_moyce_corrected_rms", "martin_moyce_corrected_max", "martin_moyce_raw_max",
                   "martin_moyce_small_corrected_max", "koshizuka_oka_raw_max"):  # every comparison, by name
        assert table.loc["dam", column] == pytest.approx(runs[column].iloc[0]), column
    assert table.loc["dam", "martin_moyce_corrected_max"] != table.loc["dam", "martin_moyce_raw_max"]
    assert "gate_shift" in pd.read_csv(tmp_path / "runs" / "dam" / "frames.csv").columns


def test_a_cavity_run_compares_with_its_own_reynolds_number_or_records_nothing_and_says_so(tmp_path):
    """Re = 400 (viscosity 0.0025) is checked against Ghia's Re = 400 table, never the Re = 100
    one; Re = 250 has no table within 1%: no ghia_* column, no profiles.csv, one line saying so in
    the output and the reason in runs.csv."""
    from fluidsim.metrics import ghia

    out = {}
    for name, viscosity in (("re400", 0.0025), ("re250", 0.004)):
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump({"name": name, "algorithm": "eulerian", "scene": "cavity", "n": 256,
                                        "frames": 2, "trials": 2, "dt": 0.05, "jit": "cached",
                                        "solver": {"viscosity": viscosity}}))
        result = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / name)])
        assert result.exit_code == 0, result.output
        out[name] = result.output
    profiles = pd.read_csv(tmp_path / "re400" / "profiles.csv")
    v = profiles[(profiles["profile"] == "v on the centreline") & (profiles["trial"] == 1)]
    assert np.allclose(v["published"], ghia(400)["v"][1]) and not np.allclose(v["published"], ghia(100)["v"][1])
    assert pd.read_csv(tmp_path / "re400" / "frames.csv")["ghia_rms"].notna().all()
    assert set(pd.read_csv(tmp_path / "re400" / "runs.csv")["validation"]) == {"Ghia et al. (1982), Re = 400"}
    frames = pd.read_csv(tmp_path / "re250" / "frames.csv")
    assert not any(c.startswith("ghia") for c in frames.columns)
    assert not (tmp_path / "re250" / "profiles.csv").exists()
    note = pd.read_csv(tmp_path / "re250" / "runs.csv")["validation"]
    assert len(note) == 2 and note.str.startswith("none: Re = 250").all()
    assert out["re250"].count("none: Re = 250") == 1 and "none:" not in out["re400"]


def test_the_frontier_across_algorithms_and_its_tables():
    """Points of two algorithms on one metric: the frontier runs over both, each error bound gets
    the cheapest point that meets it whatever its algorithm, each frame budget the most accurate
    point within it; a metric only one algorithm has stays out."""
    from fluidsim.report.tables import across_table, best_within_budget, cheapest_across

    trade = pd.DataFrame([
        {"algorithm": "eulerian", "n": 1024, "solver.advection": "linear", "metric": "tg_l2_velocity",
         "steady_median_ms": 0.3, "error": 0.27},
        {"algorithm": "eulerian", "n": 16384, "solver.advection": "maccormack", "metric": "tg_l2_velocity",
         "steady_median_ms": 3.0, "error": 0.012},
        {"algorithm": "eulerian", "n": 16384, "solver.advection": "linear", "metric": "tg_l2_velocity",
         "steady_median_ms": 2.0, "error": 0.09},
        {"algorithm": "sph-grid", "n": 4096, "solver.advection": np.nan, "metric": "tg_l2_velocity",
         "steady_median_ms": 20.0, "error": 0.40},
        {"algorithm": "sph-grid", "n": 1024, "solver.advection": np.nan, "metric": "tg_l2_velocity",
         "steady_median_ms": 0.2, "error": 0.76},
        {"algorithm": "quadtree", "n": 1024, "solver.advection": np.nan, "metric": "ghia_rms",
         "steady_median_ms": 0.1, "error": 0.001},
    ])
    across = across_table(trade)
    assert set(across["algorithm"]) == {"eulerian", "sph-grid"}  # the quadtree's metric is another
    frontier = across[across["frontier"]].sort_values("steady_median_ms")
    assert list(frontier["error"]) == [0.76, 0.27, 0.09, 0.012]  # sph-grid at 0.2 ms, then the grids
    keys = ["algorithm", "n", "solver.advection"]
    cheapest = cheapest_across(across, keys, bounds=(0.5, 0.05, 0.001)).set_index("error_at_most")
    assert cheapest.loc[0.5, "algorithm"] == "eulerian" and cheapest.loc[0.5, "steady_median_ms"] == 0.3
    assert cheapest.loc[0.05, "setting"] == "n=16384, advection=maccormack"
    assert cheapest.loc[0.001, "algorithm"] == "none measured"
    budget = best_within_budget(across, keys, budgets=(1.0, 16.7, 0.1)).set_index("budget_ms")
    assert budget.loc[1.0, "error"] == 0.27 and budget.loc[16.7, "error"] == 0.012
    assert budget.loc[0.1, "algorithm"] == "none measured"
    assert across_table(trade[trade["algorithm"] != "sph-grid"]).empty  # one algorithm per metric: nothing across


def test_table1_compares_with_the_essay_only_on_the_essays_scene():
    """The essay timed its random scene: a Taylor-Green or cavity run at one of its sizes gets no
    essay figure and no speed-up over it, a random-scene run does."""
    from fluidsim.report.tables import table1

    rows = []
    for scene, run in (("random", "a"), ("taylor_green", "b")):
        for frame in (1, 2, 3):
            rows.append({"source": "s", "run": run, "trial": 1, "algorithm": "eulerian", "n": 1024, "scene": scene,
                         "frame": frame, "ms": 1.0, "time_ns": 1_000_000, "warmup": frame == 1, "jit_ns": 0,
                         "compile_ns": 0})
    frames = pd.DataFrame(rows)
    frames["solver.advection"] = np.where(frames["scene"] == "random", "linear", "maccormack")
    runs = frames.drop_duplicates(["source", "run", "trial"]).assign(status="ok")
    table = table1(frames, runs, ["algorithm", "n", "solver.advection"]).set_index("solver.advection")
    assert table.loc["linear", "essay_mean_ms"] == 5.96 and table.loc["linear", "speedup"] == pytest.approx(5.96)
    assert np.isnan(table.loc["maccormack", "essay_mean_ms"]) and np.isnan(table.loc["maccormack", "speedup"])


def test_each_algorithm_trades_against_its_own_error():
    """A report over a cavity sweep and a dam-break sweep: the grid's points by ghia_rms, the
    particles' by martin_moyce_corrected_rms, each with its own Pareto frontier."""
    from fluidsim.report.tables import trade_table

    frames = pd.DataFrame([
        {"source": "a", "run": r, "trial": 1, "frame": f, "algorithm": "eulerian", "n": 256, "ms": ms,
         "warmup": f == 1, "jit_ns": 0, "compile_ns": 0, "ghia_rms": err, "knob": k}
        for r, k, ms, err in (("g1", 1, 1.0, 0.1), ("g2", 2, 2.0, 0.01)) for f in (1, 2, 3)] + [
        {"source": "b", "run": r, "trial": 1, "frame": f, "algorithm": "sph-grid", "n": n, "ms": ms,
         "warmup": f == 1, "jit_ns": 0, "compile_ns": 0, "knob": k}
        for r, n, k, ms in (("s1", 800, 1, 4.0), ("s2", 3200, 1, 30.0), ("s3", 3200, 2, 40.0)) for f in (1, 2, 3)])
    runs = pd.DataFrame([{"source": "b", "run": r, "trial": 1, "martin_moyce_corrected_rms": e}
                         for r, e in (("s1", 0.2), ("s2", 0.04), ("s3", 0.05))]
                        + [{"source": "a", "run": r, "trial": 1} for r in ("g1", "g2")])
    table = trade_table(frames, ["algorithm", "n", "knob"], runs).set_index(["algorithm", "steady_median_ms"])
    assert table.loc[("eulerian", 2.0), "metric"] == "ghia_rms" and table.loc[("eulerian", 2.0), "error"] == 0.01
    assert table.loc[("sph-grid", 30.0), "metric"] == "martin_moyce_corrected_rms"
    assert table["pareto"].tolist() == [True, True, True, True, False]


def test_the_report_keys_rows_by_folder_where_folders_differ_and_pyperf_names_the_machine(tmp_path):
    """Two sets of the same points from different commits: Table 1 gets a row per folder (never
    one averaged row) and says why; the pyperf export carries each folder's machine."""
    import json

    import pandas as pd

    from fluidsim.report.build import build

    timed_set(tmp_path / "sets" / "before", {("x-n16", 16): 1.0, ("x-n64", 64): 4.0}, seed=1)
    timed_set(tmp_path / "sets" / "after", {("x-n16", 16): 2.0, ("x-n64", 64): 4.0}, seed=2)
    path = build(tmp_path / "sets", tmp_path / "report", pyperf=tmp_path / "report" / "suite.json")
    text = path.read_text()
    assert "keyed by results folder (`results`): the folders differ in commit" in text
    table = pd.read_csv(tmp_path / "report" / "table1.csv")
    assert sorted(zip(table["results"], table["n"])) == [("after", 16), ("after", 64), ("before", 16), ("before", 64)]
    by = table.set_index(["results", "n"])
    assert abs(by.loc[("after", 16), "steady_mean_ms"] / by.loc[("before", 16), "steady_mean_ms"] - 2) < 0.1
    suite = json.loads((tmp_path / "report" / "suite.json").read_text())
    metadata = [{**suite.get("metadata", {}), **bench.get("metadata", {}), **run.get("metadata", {})}
                for bench in suite["benchmarks"] for run in bench["runs"]]  # pyperf hoists what runs share
    assert {m["cpu_model_name"] for m in metadata} == {"test CPU"} and {m["fluidsim_commit"] for m in metadata} == {"1", "2"}


def test_report_table_equals_numbers_recomputed_from_frames(cold_run, tmp_path):
    result = invoke("report", cold_run, "--out", tmp_path)
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "table1.csv")
    frames = pd.read_csv(cold_run / "frames.csv")
    assert table["mean_ms"].iloc[0] == pytest.approx(frames["time_ns"].mean() / 1e6)
    assert "Table 1" in (tmp_path / "report.md").read_text()
    assert invoke("report", tmp_path / "empty").exit_code == 2
