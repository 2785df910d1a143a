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
