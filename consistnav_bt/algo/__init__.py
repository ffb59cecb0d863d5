"""The paper's algorithms, as pure functions and small classes over numpy.

Nothing here knows about trees, blackboards or simulators (a test parses the imports to keep
it so: only the standard library, numpy and :mod:`consistnav_bt.task`):

- :mod:`~consistnav_bt.algo.states`     the seven executive states, Q_commit and Q_return (Sec. 3.4)
- :mod:`~consistnav_bt.algo.belief`     the memory's equations: position, belief, consistency, tiers (Sec. 3.3)
- :mod:`~consistnav_bt.algo.memory`     the Persistent Candidate Memory, vectorised (Sec. 3.3)
- :mod:`~consistnav_bt.algo.executive`  viability, priority, transition predicates, the verified gate (Sec. 3.4)
- :mod:`~consistnav_bt.algo.stability`  subgoal choice, spin budget, stall tracker, bounded recovery (Sec. 3.5)
- :mod:`~consistnav_bt.algo.baseline`   the non-executive baseline's fused object map
- :mod:`~consistnav_bt.algo.careful`    the careful peer's decaying tracks, stop rule and arrival look

The thin py_trees leaves in ``behaviours/`` call these; ``docs/executive.md`` maps each
equation to its function, leaf and YAML key.
"""
