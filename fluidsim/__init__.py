"""fluidsim: how the data structure under a 2D fluid simulation decides its cost per frame."""
__version__ = "0.1.0"

from . import plugins as _plugins, registry as _registry  # noqa: E402  (after __version__: plugins may read it)
from .kernels import flags as _flags  # noqa: E402  (numba-free: the flags and the cache tag)

# the registry reads every entry point's algorithms and scenes (fluidsim's own first) on its first read
_registry.fill_with(_plugins.load_plugins)
# a process the runner did not start keys its kernel cache on the registered homes' kernel modules too
_flags.HOME_KERNELS.append(_registry.kernel_modules)


_API = ("run", "sweep", "plan", "warmup", "open_results", "Results", "TrialsFailed", "DiskFull")


def __getattr__(name: str):
    """fluidsim.run, fluidsim.sweep, fluidsim.open_results, ...: the Python API (fluidsim/api.py),
    imported on first use, so that ``import fluidsim`` (every trial process's) stays light."""
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'fluidsim' has no attribute {name!r}")
