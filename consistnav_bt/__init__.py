"""ConsistNav-BT: the ConsistNav semantic executive as YAML-defined py_trees behaviour trees.

Modules, one concept each (the py_trees habit):

- :mod:`consistnav_bt.states`      the seven executive states of the paper (Sec. 3.4)
- :mod:`consistnav_bt.behaviour`   :class:`Leaf`, the base of every project leaf, and :class:`Param`
- :mod:`consistnav_bt.blackboard`  the blackboard namespaces and their keys
- :mod:`consistnav_bt.errors`      the error types every bad input raises
- :mod:`consistnav_bt.diagnostics` ``FILE:LINE:COL: error[CODE]`` diagnostics, collected then reported
- :mod:`consistnav_bt.yaml_source` the one bounded, positioned YAML reader (trees, suites, specs)
- :mod:`consistnav_bt.tree`        YAML -> py_trees compiler, registry, state graph, schema
- :mod:`consistnav_bt.memory`      Persistent Candidate Memory (Sec. 3.3)
- :mod:`consistnav_bt.executive`   Finite-State Executive Controller predicates (Sec. 3.4)
- :mod:`consistnav_bt.stability`   Stability-Aware Action Control (Sec. 3.5)
- :mod:`consistnav_bt.sim`, ``perception``, ``mapping``, ``planning``: the world and the stack
- :mod:`consistnav_bt.trials`      the trial runner and metrics
- :mod:`consistnav_bt.debug`       tick snapshots, replay
"""

__version__ = "0.1.0"
