"""fluidsim.registry: the registry every table and branch reads."""
import pytest

from fluidsim.config import validate
from fluidsim.runner.frames import build_solver
from fluidsim.registry import SCENES
from fluidsim.registry import stage_names


def test_an_algorithm_registered_later_is_accepted_everywhere_the_registry_is_read():
    """The registry is read live: a spec registered after import is validated, planned, given
    its family's scenes and stage list, and its solver loaded; removing it refuses it again."""
    import dataclasses

    from fluidsim import registry
    from fluidsim.config import validate
    from fluidsim.runner.frames import build_solver
    from fluidsim.registry import SCENES
    from fluidsim.registry import stage_names

    spec = dataclasses.replace(registry.get("eulerian"), name="toy-grid", title="a toy", colour="#000000")
    registry.register(spec)
    try:
        config = validate({"name": "t", "algorithm": "toy-grid", "scene": "cavity", "n": 256})
        assert config.solver_params().ordering == "red-black"
        assert "toy-grid" in registry.GRID_ALGORITHMS and registry.FAMILY["toy-grid"] == "grid"
        assert "toy-grid" in SCENES["cavity"].algorithms() and "toy-grid" not in SCENES["dam_break"].algorithms()
        assert stage_names("toy-grid", config.solver_params(), SCENES["cavity"].requires("toy-grid", config.scene_params_model())) == \
            stage_names("eulerian", config.solver_params(), SCENES["cavity"].requires("eulerian", config.scene_params_model()))
        solver = build_solver(config, threads=1)
        solver.step(config.dt)
        assert solver.is_finite()
    finally:
        registry.unregister("toy-grid")
    with pytest.raises(Exception, match="'toy-grid' is not a registered algorithm"):
        validate({"name": "t", "algorithm": "toy-grid", "n": 256})
