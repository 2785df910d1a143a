"""The homes of fluidsim's own algorithms, one package each (eulerian, quadtree, sph_brute and
sph_grid; the two SPH homes share one physics package, sph), built the way a plugin's is: a spec in the
package's ``__init__`` (numba-free), registered through fluidsim's own ``fluidsim.algorithms``
entry points (pyproject.toml), with its parameters, stages, rules and solver beside it.
``base`` is the seam every solver fills, ``stam`` what the two grid algorithms share.

``fluidsim.algorithms.AlgorithmSpec`` is the registry's, kept here for one release with a
DeprecationWarning: import it from ``fluidsim.registry``.
"""
from __future__ import annotations

import warnings


def __getattr__(name: str):
    if name == "AlgorithmSpec":  # the one re-export: the old import path, for one release
        warnings.warn("fluidsim.algorithms.AlgorithmSpec moved to fluidsim.registry.AlgorithmSpec; import it "
                      "from there (this path goes in the next release)", DeprecationWarning, stacklevel=2)
        from ..registry import AlgorithmSpec

        return AlgorithmSpec
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
