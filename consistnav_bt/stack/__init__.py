"""The navigation stack every tree shares: perception, mapping, planning, and the harness.

- :mod:`~consistnav_bt.stack.navigation`   :class:`NavigationStack`, the stack over any
  :class:`~consistnav_bt.interfaces.World`'s observations: detector, projection, maps,
  frontiers, geodesic planner (the paper's fixed stack);
- :mod:`~consistnav_bt.stack.harness`      the world-free scripted harness: a World and a
  NavStack at once, for testing trees without a simulator;
- :mod:`~consistnav_bt.stack.perception`   the simulated detector, its noise model, depth projection;
- :mod:`~consistnav_bt.stack.mapping`      occupancy/explored grids, frontiers, value map;
- :mod:`~consistnav_bt.stack.planning`     the geodesic planner, path -> discrete action.

The protocols they implement (``NavStack``, ``Detector``, ``NavQuery``) and the data they
pass (``Observation``, ``Detection``, ``Frontier``) are in :mod:`consistnav_bt.interfaces`.
"""

import warnings as _warnings

_MOVED = {"Frontier", "NavStack"}


def __getattr__(name: str):
    """``consistnav_bt.stack.NavStack`` / ``.Frontier``: the first release's module
    ``consistnav_bt/stack.py`` held them; they are in :mod:`consistnav_bt.interfaces` now."""
    if name in _MOVED:
        _warnings.warn(f"consistnav_bt.stack.{name} is deprecated and will be removed in the next "
                       f"release; import it from consistnav_bt.interfaces", DeprecationWarning,
                       stacklevel=2)
        from consistnav_bt import interfaces

        return getattr(interfaces, name)
    raise AttributeError(f"module 'consistnav_bt.stack' has no attribute {name!r}")
