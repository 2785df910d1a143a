"""fluidsim.render: pictures of the fluid."""
import pytest

from fluidsim.cli import app

from .helpers import runner, scene_config


@pytest.mark.parametrize("algorithm,scene", [("eulerian", "plume"), ("quadtree", "plume"), ("eulerian", "cavity"),
                                             ("sph-brute", "dam_break"), ("sph-grid", "random")])
def test_render_writes_readable_pictures_that_are_not_blank(algorithm, scene, tmp_path):
    from matplotlib.image import imread
    from PIL import Image

    from fluidsim.render import render

    changes = {"solver": {"dtype": "float64", "criterion": "activity"}} if algorithm == "quadtree" else {}
    cfg = scene_config(algorithm, scene, **changes)
    written = render(cfg, [0, 2], tmp_path / "out", progress=False)
    assert [p.name for p in written] == ["frame_0000.png", "frame_0002.png", "animation.gif"]
    for path in written[:2]:
        image = imread(path)
        assert image.shape[0] > 300 and image.shape[1] > 300
        assert image[..., :3].std() > 0.05  # a picture, not a blank page
    gif = Image.open(written[2])
    assert gif.n_frames == 2
    assert render(cfg, [1], tmp_path / "one.gif", progress=False) == [tmp_path / "one.gif"]


def test_render_refuses_bad_frames_in_one_line(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("name: c\nalgorithm: eulerian\nn: 64\n")
    for frames in ("-1", "a,b"):
        result = runner.invoke(app, ["render", str(path), "--frames", frames, "--out", str(tmp_path / "r")])
        assert result.exit_code == 2 and "--frames" in result.output and len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_only_leaves_wide_enough_to_see_are_outlined():
    import numpy as np

    from fluidsim.render import OUTLINE_MIN_PIXELS, outlined

    side, pixels = 256, 400.0  # a cell is 1.56 px: a leaf of 4 cells 6.25 px
    leaves = np.array([[0, 1, 0, 1], [0, 2, 0, 2], [0, 4, 0, 4], [0, 128, 0, 128]])
    assert outlined(leaves, side, pixels).tolist() == [False, False, True, True]
    assert outlined(leaves, side, pixels, minimum=2 * OUTLINE_MIN_PIXELS).tolist() == [False, False, False, True]


def test_a_refined_tree_does_not_hide_the_field_under_its_outlines(tmp_path):
    """A plume refined to 256^2: the picture with outlines differs from the field alone in under a
    tenth of its pixels (every leaf outlined covered the refined plume)."""
    import io

    import numpy as np
    from PIL import Image

    from fluidsim.config import validate
    from fluidsim.render import _pyplot, draw
    from fluidsim.runner.frames import build_solver

    cfg = validate({"name": "r", "algorithm": "quadtree", "scene": "plume", "n": 256 * 256, "frames": 1, "dt": 0.05,
                    "solver": {"criterion": "activity", "start": "full", "adapt": False, "block": 1}})
    state = build_solver(cfg, threads=1).export()
    assert len(state["leaves"]) == 256 * 256  # every leaf a finest cell
    plt = _pyplot()

    def picture(with_leaves):
        fig, ax = plt.subplots(figsize=(5.2, 4.4), dpi=100, layout="constrained")
        draw(ax, "quadtree", state if with_leaves else {k: v for k, v in state.items() if k != "leaves"}, 1.0, "t")
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png")
        plt.close(fig)
        return np.asarray(Image.open(buffer).convert("RGB"), dtype=float)

    changed = np.any(np.abs(picture(True) - picture(False)) > 8, axis=-1)
    assert changed.mean() < 0.1
