"""fluidsim: how the data structure under a 2D fluid simulation decides its cost per frame."""
__version__ = "0.1.0"

from . import plugins as _plugins  # noqa: E402  (after __version__: plugins may read it)

_plugins.load()  # algorithms and scenes of packages installed beside fluidsim (fluidsim/plugins.py)
