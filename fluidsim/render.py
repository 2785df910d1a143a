"""``fluidsim render``: pictures of the fluid, as the essay's Figures 1-9 showed it.

Grids: density as an image (speed where a scene carries no density) with velocity streamlines;
the quadtree adds its leaves outlined (the essay's Figure 3), those wide enough to see
(``OUTLINE_MIN_PIXELS``), so that small leaves do not hide the field. Particles: dots coloured by density.
Frames are PNG files and an animated GIF (matplotlib's Pillow writer; no external encoder).
The solver runs here in this process, untimed: rendering never happens inside a timed frame.
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .config import RunConfig
from .registry import FAMILY
from .results import atomic_write_bytes


class RenderError(ValueError):
    """Bad render request; ``str()`` is one line."""


def parse_frames(text: str) -> list[int]:
    """``"0,5,10"`` -> those frames; ``"20"`` -> 0..20 (frame 0 is the initial state)."""
    try:
        values = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise RenderError(f"--frames: expected a count (e.g. 20) or a list (e.g. 0,5,10), got {text!r}") from None
    if not values or min(values) < 0:
        raise RenderError(f"--frames: frames are numbers >= 0 (0 is the initial state), got {text!r}")
    return list(range(values[0] + 1)) if len(values) == 1 and "," not in text else sorted(set(values))


_BLUE = np.array([0.15, 0.35, 1.0])
_YELLOW = np.array([1.0, 0.85, 0.1])


def _two_fluids():
    from matplotlib.colors import ListedColormap

    return ListedColormap([_BLUE, _YELLOW])


def _circle(cx, cy, r):
    from matplotlib.patches import Circle

    return Circle((cx, cy), r, facecolor="0.6", edgecolor="k", linewidth=0.8)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


OUTLINE_MIN_PIXELS = 6.0
"""A quadtree leaf narrower than this on the picture is not outlined: outlines a few pixels apart
would cover the field they divide (a refined plume was all cyan)."""


def outlined(leaves: np.ndarray, side: int, pixels_per_box: float, minimum: float = OUTLINE_MIN_PIXELS) -> np.ndarray:
    """Which leaves (rows i0, i1, j0, j1 in finest cells) are outlined: those at least ``minimum``
    pixels wide when the box is ``pixels_per_box`` pixels across."""
    leaves = np.asarray(leaves)
    return (leaves[:, 1] - leaves[:, 0]) / side * pixels_per_box >= minimum


def draw(ax, algorithm: str, state: dict, extent: float, title: str) -> None:
    """One picture of ``state`` (as ``export()`` gives it) on ``ax``."""
    if FAMILY[algorithm] == "particles":
        rho = state["rho"]
        size = max(0.2, 4000 / max(len(rho), 1))
        if "fluid" in state:  # two fluids: blue and yellow, as the essay's Figure 1
            ax.scatter(state["x"], state["y"], c=np.where(state["fluid"] == 0, 0, 1), s=size, linewidths=0,
                       cmap=_two_fluids(), vmin=0, vmax=1)
        else:
            dots = ax.scatter(state["x"], state["y"], c=rho, s=size, cmap="viridis",
                              vmin=float(np.min(rho)), vmax=float(np.max(rho)) + 1e-12, linewidths=0)
            ax.figure.colorbar(dots, ax=ax, label="density (kg/m²)")
        for cx, cy, r in state.get("obstacles", ()):
            ax.add_patch(_circle(cx, cy, r))
        ax.set(xlim=(0, extent), ylim=(0, extent), xlabel="x (m)", ylabel="y (m)")
    else:
        density, u, v = state["density"], state["u"], state["v"]
        side = density.shape[0]
        carried = bool(np.any(density))
        if "dye" in state:  # two fluids: hue = the second fluid's share, brightness = density
            share = np.clip(np.divide(state["dye"], density, out=np.zeros_like(density), where=density > 1e-12), 0, 1)
            light = np.clip(density / max(float(density.max()), 1e-12), 0, 1)[..., None]
            rgb = light * (_BLUE + (_YELLOW - _BLUE) * share[..., None])
            ax.imshow(rgb, origin="lower", extent=(0, 1, 0, 1), interpolation="nearest")
        else:
            image = density if carried else np.hypot(u, v)
            shown = ax.imshow(image, origin="lower", extent=(0, 1, 0, 1), cmap="magma" if carried else "viridis",
                              interpolation="nearest")
            ax.figure.colorbar(shown, ax=ax, label="density" if carried else "speed (box lengths / time)")
        if "solid" in state:  # obstacles: masked cells, drawn as solid grey
            ax.imshow(np.ma.masked_where(~state["solid"], np.ones_like(density)), origin="lower", extent=(0, 1, 0, 1),
                      cmap="Greys", vmin=0, vmax=2.5, interpolation="nearest")
        step = max(1, side // 32)
        centres = (np.arange(0, side, step) + 0.5 * step) / side
        us, vs = u[::step, ::step][:len(centres), :len(centres)], v[::step, ::step][:len(centres), :len(centres)]
        if np.any(us) or np.any(vs):
            ax.streamplot(centres, centres, us, vs, color="white", linewidth=0.6, density=1.2, arrowsize=0.6)
        if "leaves" in state:
            from matplotlib.collections import LineCollection

            keep = outlined(state["leaves"], side, ax.get_window_extent().width)
            i0, i1, j0, j1 = (state["leaves"][keep, k] / side for k in range(4))
            segments = np.stack([np.stack([np.c_[i0, j0], np.c_[i1, j0]], 1), np.stack([np.c_[i1, j0], np.c_[i1, j1]], 1),
                                 np.stack([np.c_[i1, j1], np.c_[i0, j1]], 1), np.stack([np.c_[i0, j1], np.c_[i0, j0]], 1)])
            ax.add_collection(LineCollection(segments.reshape(-1, 2, 2), colors="cyan", linewidths=0.3, alpha=0.7))
            if not keep.all():  # where leaves are small the field itself is the picture
                ax.text(0.01, 0.01, f"leaves under {OUTLINE_MIN_PIXELS:g} px not outlined ({int((~keep).sum())} of "
                        f"{len(keep)})", transform=ax.transAxes, fontsize=6, color="cyan", alpha=0.9)
        ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="x (box lengths)", ylabel="y (box lengths)")
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)


def render(config: RunConfig, frames: list[int], out: Path, progress: bool = True, console=None) -> list[Path]:
    """Run ``config``'s scene to the last requested frame, drawing each requested one.

    ``out`` ending in ``.gif`` writes that animation only; otherwise ``out`` is a folder that
    receives ``frame_NNNN.png`` per frame and ``animation.gif``. Returns the files written.
    """
    from PIL import Image
    from rich.progress import Progress

    from .runner.frames import build_solver

    plt = _pyplot()
    solver = build_solver(config, threads=config.threads if isinstance(config.threads, int) else 1)
    extent = getattr(solver, "size_value", 1.0)
    gif_only = out.suffix.lower() == ".gif"
    folder = out.parent if gif_only else out
    folder.mkdir(parents=True, exist_ok=True)
    written, images = [], []
    wanted = set(frames)
    with Progress(console=console, disable=not progress, transient=True) as bar:
        task = bar.add_task(f"render {config.name}", total=max(frames) + 1)
        for frame in range(max(frames) + 1):
            if frame > 0:
                solver.step(config.dt)  # untimed: this is a picture, not a measurement
            bar.advance(task)
            if frame not in wanted:
                continue
            fig, ax = plt.subplots(figsize=(5.2, 4.4), dpi=100, layout="constrained")
            state = solver.export()
            if getattr(solver, "circles", None) is not None and len(solver.circles):
                state["obstacles"] = [tuple(map(float, c)) for c in solver.circles]
            draw(ax, config.algorithm, state, extent,
                 f"{config.algorithm}, {config.scene}, n = {config.n}: frame {frame}, t = {frame * config.dt:.4g}")
            buffer = io.BytesIO()
            fig.savefig(buffer, format="png")
            plt.close(fig)
            images.append(Image.open(io.BytesIO(buffer.getvalue())).convert("RGB"))
            if not gif_only:
                path = folder / f"frame_{frame:04d}.png"
                atomic_write_bytes(path, buffer.getvalue())
                written.append(path)
    gif = out if gif_only else folder / "animation.gif"
    buffer = io.BytesIO()
    size = images[0].size
    images = [image.resize(size) for image in images]
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:], duration=120, loop=0)
    atomic_write_bytes(gif, buffer.getvalue())
    return written + [gif]
