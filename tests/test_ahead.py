"""Compiling ahead (runner.ahead): a cold trial records its kernel list; the next cold trial of
the same kernel set compiles the list in parallel processes into its own empty cache before its
set-up, so that no frame compiles, with the same results bit for bit; the essay's configs compile
serially; the list names only what a run passes; a helper that dies stalls nothing."""
import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from fluidsim.runner.ahead import compile_claimed, kernel_id, read_list, schedule

from .conftest import ROOT

CONFIG = {"name": "ahead", "algorithm": "eulerian", "scene": "random", "n": 64, "frames": 2, "trials": 3, "dt": 0.1,
          "seed": 1, "jit": "cold", "threads": 1, "compile_workers": 2,
          "solver": {"linear_solver": "gauss-seidel", "advection": "linear", "warm_start": False}}


def _run(tmp_path, config: dict, worker_env, lists) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    path = tmp_path / f"{config['name']}.yaml"
    path.write_text(yaml.safe_dump(config))
    out = tmp_path / config["name"]
    done = subprocess.run([sys.executable, "-m", "fluidsim", "run", str(path), "--out", str(out)], cwd=ROOT,
                          env={**worker_env, "FLUIDSIM_KERNEL_LISTS": str(lists)}, capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stderr
    if config.get("compile", "parallel") == "parallel" and config["trials"] > 1:
        assert "ahead ms" in done.stdout  # the summary shows the seconds compiled ahead beside the frames'
    return (pd.read_csv(out / "runs.csv"), pd.read_csv(out / "frames.csv"),
            json.loads((out / "meta.json").read_text()))


def test_a_cold_trial_lists_its_kernels_and_the_next_compiles_them_ahead(tmp_path, worker_env):
    lists = tmp_path / "lists"
    runs, frames, meta = _run(tmp_path, CONFIG, worker_env, lists)
    notes = runs.sort_values("trial")["compile"].tolist()
    assert notes[0].startswith("serial: no kernel list"), notes
    assert all(note == f"parallel: 2 processes, {notes[1].split(', ')[1]}" for note in notes[1:]), notes
    assert notes[1].endswith("kernels listed"), notes  # none failed, no helper failed
    assert meta["compile"]["ahead"]["compile"] == "parallel" and len(meta["compile"]["ahead"]["outcomes"]) == 2
    one = runs["trial"].min()
    first, later = runs[runs["trial"] == one].iloc[0], runs[runs["trial"] > one]
    assert first["ahead_jit_ms"] < 100 < later["ahead_jit_ms"].min()  # reading no list; compiling
    # the trials that compiled ahead compiled nothing in a frame; the first compiled in frame 1
    compiled = frames.groupby("trial")["compile_ns"].sum()
    assert compiled[one] > 0 and (compiled[compiled.index > one] == 0).all(), compiled
    # the same compiled code: the same fields, bit for bit
    columns = [c for c in ("mass", "kinetic_energy", "max_divergence") if c in frames.columns]
    assert columns
    by_trial = [frames[frames["trial"] == t].sort_values("frame")[columns].to_numpy() for t in sorted(set(runs["trial"]))]
    for other in by_trial[1:]:
        np.testing.assert_array_equal(other, by_trial[0])
    # the list: findable kernels, each callee scheduled before its callers
    (path,) = lists.rglob("eulerian-*.pkl")
    kernels = read_list(path)
    assert kernels and all(k["id"] == kernel_id(k["module"], k["qualname"], k["args"]) for k in kernels)
    order = {k["id"]: i for i, k in enumerate(kernels)}
    assert any(k["needs"] for k in kernels)
    for kernel in kernels:
        assert all(order[need] < order[kernel["id"]] for need in kernel["needs"] if need in order)


def test_compile_serial_compiles_as_each_kernel_is_called(tmp_path, worker_env):
    lists = tmp_path / "lists"
    runs, frames, meta = _run(tmp_path, {**CONFIG, "compile": "serial", "trials": 2}, worker_env, lists)
    assert (runs["compile"] == "serial (compile: serial)").all() and (runs["ahead_jit_ms"] == 0).all()
    assert (frames[frames["frame"] == 1]["compile_ns"] > 0).all()  # each trial compiles in its frame 1
    assert meta["compile"]["ahead"]["compile"] == "serial"
    assert list(lists.rglob("eulerian-*.pkl")), "a serial cold trial records its list too"


def test_a_quadtree_that_does_not_adapt_lists_no_adaptation_kernel(tmp_path, worker_env):
    """The quadtree's adaptation kernels compile only where it adapts (the list is what the
    trial compiled, as each kernel was first called)."""
    lists = tmp_path / "lists"
    config = {**CONFIG, "name": "still", "algorithm": "quadtree", "n": 64, "trials": 1, "frames": 1,
              "solver": {"adapt": False}}
    _run(tmp_path, config, worker_env, lists)
    (path,) = lists.rglob("quadtree-*.pkl")
    modules = {k["module"].rsplit(".", 1)[-1] for k in read_list(path)}
    assert modules and "adaptation" not in modules, modules


def _kernel(ident: str, seconds: float, needs=()) -> dict:
    return {"id": ident, "module": "fluidsim.kernels._jit", "qualname": "runtime_probe", "args": (), "seconds": seconds,
            "needs": list(needs)}


def test_schedule_puts_callees_first_and_the_longest_chain_first():
    kernels = [_kernel("leaf", 0.1), _kernel("big", 2.9), _kernel("caller", 1.0, ["leaf"]),
               _kernel("top", 2.0, ["caller"])]
    order = [k["id"] for k in schedule(kernels)]
    # leaf holds up caller and top (0.1 + 1.0 + 2.0 = 3.1 s): before big (2.9 s)
    assert order == ["leaf", "caller", "big", "top"]


def test_a_claim_never_done_stalls_its_callers_only_as_long_as_stall_s(tmp_path):
    """A helper that died leaves a claim without its ``.done``: after ``stall_s`` the callers
    waiting on it are compiled anyway."""
    from numba import types

    args = (types.Array(types.float64, 1, "C"),)
    kernels = [_kernel("dead", 1.0), {**_kernel("waits", 0.5, ["dead"]), "args": args}]
    (tmp_path / "0").touch()  # claimed by a process that never finished it
    rows = compile_claimed(kernels, tmp_path, 0, poll_s=0.001, stall_s=0.05)
    assert [row["kernel"] for row in rows] == ["kernels._jit.runtime_probe"] and "error" not in rows[0]
    assert (tmp_path / "1.done").exists()


@pytest.mark.parametrize("value", ["fast", 0, -1])
def test_bad_compile_settings_are_refused_in_one_line(tmp_path, value, worker_env):
    key = "compile" if value == "fast" else "compile_workers"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({**CONFIG, key: value}))
    done = subprocess.run([sys.executable, "-m", "fluidsim", "run", str(path), "--out", str(tmp_path / "out")],
                          cwd=ROOT, env=worker_env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert key in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert os.listdir(tmp_path) == ["bad.yaml"]  # no results folder begun


def test_compile_ahead_in_this_process_starts_its_own_helpers(tmp_path):
    """run_trial called in-process (no helpers started before it): compile_ahead starts them,
    tells them to go, and every listed kernel is compiled once, by one process or the other."""
    from types import SimpleNamespace

    from fluidsim.runner.ahead import compile_ahead, write_list

    kernels = _probes(("int16", "uint16", "int8"))
    path = tmp_path / "list.pkl"
    write_list(path, kernels)
    note, rows = compile_ahead(SimpleNamespace(known=read_list(path), path=path), 2)
    assert note == "parallel: 2 processes, 3 kernels listed", note
    assert len(rows) == 3 and not any("error" in row for row in rows), rows
    assert {row["process"] for row in rows} <= {0, 1}


def _probes(dtypes) -> list[dict]:
    """runtime_probe's list entries for 1-d arrays of ``dtypes``."""
    from numba import types

    kernels = [{**_kernel("", 0.1), "args": (types.Array(getattr(types, t), 1, "C"),)} for t in dtypes]
    for kernel in kernels:
        kernel["id"] = kernel_id(kernel["module"], kernel["qualname"], kernel["args"])
    return kernels


LOADS = """
import json, sys, numpy as np
from fluidsim.kernels._jit import runtime_probe
for name in sys.argv[1].split(","):
    runtime_probe(np.zeros(3, name))
print(json.dumps([sum(runtime_probe.stats.cache_hits.values()), sum(runtime_probe.stats.cache_misses.values())]))
"""


def test_two_helpers_compiling_signatures_of_one_kernel_keep_every_one_in_the_cache(tmp_path, worker_env):
    """numba's cache index of a function is read, changed and written back: two processes that
    save two of its signatures at once could lose one (guard_cache_writes locks it). Two helpers
    compile six signatures of one kernel into an empty cache at the same moment; a fresh process
    then loads all six and compiles none."""
    from fluidsim.runner.ahead import LIST_NAME, write_list

    dtypes = ("int8", "uint8", "int16", "uint16", "int32", "uint32")
    claims, cache = tmp_path / "claims", tmp_path / "cache"
    claims.mkdir()
    write_list(claims / LIST_NAME, _probes(dtypes))
    env = {**worker_env, "NUMBA_CACHE_DIR": str(cache), "FLUIDSIM_PARENT_PID": str(os.getpid())}
    helpers = [subprocess.Popen([sys.executable, "-m", "fluidsim.runner.ahead", str(claims / LIST_NAME), str(claims),
                                 str(k)], env=env, stdout=subprocess.PIPE, text=True) for k in (1, 2)]
    import time

    time.sleep(2.0)  # both imported and waiting
    (claims / "go").touch()
    rows = [row for helper in helpers for row in json.loads(helper.communicate(timeout=300)[0].strip().splitlines()[-1])]
    assert len(rows) == 6 and not any("error" in row for row in rows), rows
    loaded = subprocess.run([sys.executable, "-c", LOADS, ",".join(dtypes)], env={**worker_env, "NUMBA_CACHE_DIR": str(cache)},
                            capture_output=True, text=True, timeout=300, check=True)
    assert json.loads(loaded.stdout.strip().splitlines()[-1]) == [6, 0]
