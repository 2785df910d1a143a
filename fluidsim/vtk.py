"""VTK time series of a trial (meshio), with the ParaView .pvd collection that orders them.

Grids are unstructured quads, one per cell (the quadtree: one per leaf) with cell data
``density`` and ``velocity``; particles are vertex cells with point data ``density`` and
``velocity``. Each frame is ``<stem>/frame_NNNN.vtu``; ``<stem>.pvd`` lists them with their
simulated time and is rewritten after every frame, so it is valid whenever a trial stops.
meshio is an optional extra (``pip install -e '.[vtk]' in the fluidsim clone``).
"""
from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .results import atomic_write_text


def _quads(i0, i1, j0, j1, side: int):
    """Points and quad cells of rectangles [i0, i1] x [j0, j1] (cell units), in box lengths."""
    corners = np.stack([np.c_[i0, j0], np.c_[i1, j0], np.c_[i1, j1], np.c_[i0, j1]], axis=1) / side
    points = np.c_[corners.reshape(-1, 2), np.zeros(corners.shape[0] * 4)]
    return points, np.arange(points.shape[0]).reshape(-1, 4)


def mesh(state: dict[str, np.ndarray]):
    """A meshio.Mesh of one exported state (grid, quadtree or particles)."""
    import meshio

    if "x" in state:  # particles
        n = state["x"].shape[0]
        points = np.c_[state["x"], state["y"], np.zeros(n)]
        velocity = np.c_[state["vx"], state["vy"], np.zeros(n)]
        return meshio.Mesh(points, [("vertex", np.arange(n).reshape(-1, 1))],
                           point_data={"density": np.asarray(state["rho"], np.float64), "velocity": velocity})
    side = state["density"].shape[0]
    if "leaves" in state:  # the quadtree: one quad per leaf (per cell of a block leaf), its value read at
        leaves = state["leaves"]  # its lower-left finest cell
        i0, i1, j0, j1 = (leaves[:, k] for k in range(4))
        block = int(state.get("block", 1))
        if block > 1:  # b x b cells a leaf, each (leaf side / b) finest cells wide
            shape = (len(leaves), block, block)  # leaf, row, column
            width = ((i1 - i0) // block)[:, None, None]
            offsets = np.arange(block)
            i0 = np.broadcast_to(i0[:, None, None] + offsets[None, None, :] * width, shape).ravel()
            j0 = np.broadcast_to(j0[:, None, None] + offsets[None, :, None] * width, shape).ravel()
            width = np.broadcast_to(width, shape).ravel()
            i1, j1 = i0 + width, j0 + width
        pick = (j0, i0)
    else:
        j, i = np.divmod(np.arange(side * side), side)
        i0, i1, j0, j1 = i, i + 1, j, j + 1
        pick = (j, i)
    points, quads = _quads(i0, i1, j0, j1, side)
    u, v = state["u"][pick], state["v"][pick]
    return meshio.Mesh(points, [("quad", quads)],
                       cell_data={"density": [np.asarray(state["density"][pick], np.float64)],
                                  "velocity": [np.c_[u, v, np.zeros_like(u)].astype(np.float64)]})


class VtkSeries:
    """``<folder>/<stem>/frame_NNNN.vtu`` per written frame, listed in ``<folder>/<stem>.pvd``."""

    def __init__(self, folder: Path, stem: str):
        import meshio  # noqa: F401  (fail before the first frame if the extra is missing)

        self.folder, self.stem = Path(folder), stem
        (self.folder / stem).mkdir(parents=True, exist_ok=True)
        self.entries: list[tuple[float, str]] = []

    def write(self, frame: int, time: float, state: dict[str, np.ndarray]) -> None:
        import meshio

        name = f"{self.stem}/frame_{frame:04d}.vtu"
        tmp = self.folder / f"{self.stem}/.frame_{frame:04d}.tmp.vtu"
        meshio.write(tmp, mesh(state), file_format="vtu")
        tmp.replace(self.folder / name)
        self.entries.append((time, name))
        lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">', "  <Collection>"]
        lines += [f'    <DataSet timestep="{t!r}" part="0" file={quoteattr(f)}/>' for t, f in self.entries]
        lines += ["  </Collection>", "</VTKFile>", ""]
        atomic_write_text(self.folder / f"{self.stem}.pvd", "\n".join(lines))
