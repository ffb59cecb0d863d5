"""The simulated world: scene specs, the apartment generator, the pybullet world, episodes.

- :mod:`~consistnav_bt.sim.spec` — the scene spec format (its checking YAML loader is
  :mod:`~consistnav_bt.sim.spec_loader`, re-exported there);
- :mod:`~consistnav_bt.sim.generator` — the procedural ``apartment`` generator;
- :mod:`~consistnav_bt.sim.objects` — categories and their primitive shapes;
- :mod:`~consistnav_bt.sim.world` — :class:`PyBulletWorld` (imports pybullet; load it lazily);
- :mod:`~consistnav_bt.sim.grid` — the ground-truth navigable grid and geodesic distances;
- :mod:`~consistnav_bt.sim.episodes` — ObjectNav episodes, view points, success;
- :mod:`~consistnav_bt.sim.catalog` — spec names and a suite's ``scenes:`` block.
"""

from consistnav_bt.sim.catalog import scenes_from_suite

__all__ = ["scenes_from_suite"]
