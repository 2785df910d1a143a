"""Saved states: a restart continues bit for bit, and VTK series ParaView can open."""
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml

from fluidsim.cli import app
from fluidsim.config import validate
from fluidsim.results import load_checkpoint, load_state
from fluidsim.runner import worker

from .helpers import runner

CASES = {
    "eulerian": {"algorithm": "eulerian", "scene": "plume", "n": 256, "dt": 0.05, "solver": {"dtype": "float32"}},
    "quadtree": {"algorithm": "quadtree", "scene": "plume", "n": 256, "dt": 0.05,
                 "solver": {"criterion": "activity", "balance": True}},  # blocks of 4 (block: auto)
    "quadtree-cells": {"algorithm": "quadtree", "scene": "plume", "n": 256, "dt": 0.05,
                       "solver": {"criterion": "activity", "balance": True, "block": 1}},
    "sph-grid": {"algorithm": "sph-grid", "scene": "dam_break", "n": 300, "dt": 0.002, "solver": {"substeps": "auto"}},
    "sph-brute": {"algorithm": "sph-brute", "scene": "random", "n": 200, "dt": 1e-5, "solver": {}},
}


def trial(tmp_path, tag, frames, restart=None, vtk=False, **case):
    """One trial through the worker's own entry point, in this process; returns its state file."""
    config = validate({"name": "st", "frames": frames, "trials": 1, "seed": 4, "jit": "warm", **case})
    spec = {"config": config.model_dump(mode="json"), "trial": 1, "threads": 1,
            "state_path": str(tmp_path / f"{tag}.npz"), "restart_path": str(restart) if restart else None,
            "vtk_dir": str(tmp_path / f"vtk-{tag}") if vtk else None}
    (tmp_path / f"{tag}.json").write_text(json.dumps(spec))
    assert worker.main([str(tmp_path / f"{tag}.json"), str(tmp_path / f"{tag}-result.json")]) == 0
    result = json.loads((tmp_path / f"{tag}-result.json").read_text())
    assert result["status"] == "ok", result["status"]
    return tmp_path / f"{tag}.npz"


@pytest.mark.parametrize("algorithm", list(CASES))
def test_a_restart_continues_bit_for_bit(algorithm, tmp_path):
    case = CASES[algorithm]
    whole = trial(tmp_path, "whole", 6, **case)
    half = trial(tmp_path, "half", 3, **case)
    resumed = trial(tmp_path, "resumed", 3, restart=half, **case)
    a, b = load_state(whole), load_state(resumed)
    assert set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)
    saved = load_checkpoint(resumed)
    assert saved["frames"] == 6 and saved["time"] == pytest.approx(6 * case["dt"])
    assert not np.array_equal(load_state(half)[next(iter(a))], a[next(iter(a))])  # the halves really differ


@pytest.mark.parametrize("algorithm", ["eulerian", "quadtree", "quadtree-cells", "sph-grid"])
def test_vtk_series_holds_every_frame_with_its_time(algorithm, tmp_path):
    import meshio

    case = CASES[algorithm]
    state = trial(tmp_path, "v", 3, vtk=True, **case)
    root = ET.parse(tmp_path / "vtk-v" / "st-trial1.pvd").getroot()
    entries = [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]
    assert [t for t, _ in entries] == pytest.approx([0.0, case["dt"], 2 * case["dt"], 3 * case["dt"]])
    final = load_state(state)
    mesh = meshio.read(tmp_path / "vtk-v" / entries[-1][1])
    if algorithm.startswith("sph"):
        assert np.allclose(mesh.point_data["density"], final["rho"]) and mesh.points.shape[0] == case["n"]
    else:
        density = mesh.cell_data["density"][0]
        cells = final["leaves"].shape[0] * int(final.get("block", 1)) ** 2 if "leaves" in final else case["n"]
        assert density.shape == (cells,) and mesh.points.shape[0] == 4 * cells
        area = np.prod(np.ptp(mesh.points[mesh.cells[0].data][:, :, :2], axis=1), axis=1)
        assert np.isclose(area.sum(), 1.0)  # the cells tile the box
        assert np.isclose((density * area).sum(), final["density"].mean())  # same mass as the state


def test_a_restart_with_another_config_is_refused(tmp_path):
    half = trial(tmp_path, "half", 2, **CASES["eulerian"])
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({"name": "st", **CASES["eulerian"], "n": 1024, "frames": 1, "trials": 1}))
    result = runner.invoke(app, ["run", str(path), "--restart", str(half), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2 and "--restart" in result.output and "n = 256" in result.output
    assert not (tmp_path / "o").exists()
