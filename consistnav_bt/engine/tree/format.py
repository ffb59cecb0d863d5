"""The tree format's vocabulary: its keys, its keywords, their settings (TREE_FORMAT.md).

One place says what the format is made of, so the phases that read it (the
:mod:`~consistnav_bt.engine.tree.loader`, the :mod:`~consistnav_bt.engine.tree.builder` and
the built-in :mod:`~consistnav_bt.engine.tree.forms`) and the JSON Schema
(:mod:`~consistnav_bt.engine.tree.schema`) cannot disagree:

- the top-level keys of a file (:data:`TOP_KEYS`; ``extends`` is this project's extension),
  the tree name's and a ``$name`` reference's patterns, the one :data:`VERSION`;
- the composites (:data:`COMPOSITES`, their settings), the decorators (:data:`DECORATORS`:
  keyword, py_trees class, settings) and every lower-case :data:`KEYWORDS`;
- :data:`MAX_NODES`, the compiler's guard against trees that multiply.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import OneShotPolicy, ParallelPolicy

from consistnav_bt.engine.behaviour import Param
from consistnav_bt.engine.tree import controls

#: The only format version.
VERSION = 1

#: Top-level keys of a tree file (``extends`` is this project's extension of TREE_FORMAT.md:
#: a variant names the tree it derives from and replaces only what differs).
TOP_KEYS = ("version", "name", "description", "extends", "params", "subtrees", "root")

#: A tree's name.
TREE_NAME = re.compile(r"^[a-z][a-z0-9_]*$")

#: A ``$name`` reference (the whole scalar).
REF = re.compile(r"^\$([A-Za-z_][A-Za-z0-9_]*)$")

#: Compiling stops adding nodes past this many (a guard against alias or subtree blow-ups).
MAX_NODES = 20000

#: py_trees' composites, then the BT.CPP/Nav2 controls of :mod:`consistnav_bt.engine.tree.controls`.
COMPOSITES = ("sequence", "selector", "parallel", *controls.CONTROLS)
PARALLEL_POLICIES = {"success_on_all": ParallelPolicy.SuccessOnAll,
                     "success_on_one": ParallelPolicy.SuccessOnOne}
COMPOSITE_SETTINGS: dict[str, dict[str, Param]] = {
    "sequence": {"memory": Param(bool, False, "resume from the running child (true) or "
                                              "re-tick from the first child (false)")},
    "selector": {"memory": Param(bool, False, "resume from the running child (true) or "
                                              "re-tick from the first child (false)")},
    "parallel": {"policy": Param(str, "success_on_all", "SUCCESS when all children succeed, "
                                 "or when one does", choices=tuple(PARALLEL_POLICIES))},
    **{kw: c.params for kw, c in controls.CONTROLS.items()},
}


@dataclass(frozen=True)
class DecoratorType:
    """A decorator keyword: its py_trees class, its settings and which are required."""

    keyword: str
    cls: type
    description: str
    params: dict[str, Param] = field(default_factory=dict)
    required: frozenset[str] = frozenset()

    def build(self, name: str, child, settings: dict[str, Any]):
        kwargs = dict(settings)
        if self.keyword == "one_shot":
            kwargs["policy"] = ONE_SHOT_POLICIES[kwargs["policy"]]
        return self.cls(name=name, child=child, **kwargs)


ONE_SHOT_POLICIES = {"on_completion": OneShotPolicy.ON_COMPLETION,
                     "on_successful_completion": OneShotPolicy.ON_SUCCESSFUL_COMPLETION}

_D = py_trees.decorators
DECORATORS: dict[str, DecoratorType] = {d.keyword: d for d in (
    DecoratorType("inverter", _D.Inverter, "SUCCESS <-> FAILURE"),
    DecoratorType("retry", _D.Retry, "re-run the child after a FAILURE, up to num_failures times",
                  {"num_failures": Param(int, 1, "failures allowed before FAILURE", range=(1, None))},
                  frozenset({"num_failures"})),
    DecoratorType("repeat", _D.Repeat, "re-run the child after a SUCCESS until num_success successes",
                  {"num_success": Param(int, 1, "successes needed (-1: for ever)", range=(-1, None))},
                  frozenset({"num_success"})),
    DecoratorType("failure_is_success", _D.FailureIsSuccess, "FAILURE -> SUCCESS"),
    DecoratorType("success_is_failure", _D.SuccessIsFailure, "SUCCESS -> FAILURE"),
    DecoratorType("failure_is_running", _D.FailureIsRunning, "FAILURE -> RUNNING"),
    DecoratorType("running_is_failure", _D.RunningIsFailure, "RUNNING -> FAILURE"),
    DecoratorType("running_is_success", _D.RunningIsSuccess, "RUNNING -> SUCCESS"),
    DecoratorType("success_is_running", _D.SuccessIsRunning, "SUCCESS -> RUNNING"),
    DecoratorType("timeout", _D.Timeout, "FAILURE if the child runs longer than duration seconds",
                  {"duration": Param(float, 5.0, "seconds", range=(0.0, None))},
                  frozenset({"duration"})),
    DecoratorType("one_shot", _D.OneShot, "run the child to completion once, then keep its status",
                  {"policy": Param(str, "on_completion", "on_completion or on_successful_completion",
                                   choices=tuple(ONE_SHOT_POLICIES))}),
)}

DECORATORS.update({kw: DecoratorType(kw, cls, desc, params, required)
                   for kw, (cls, desc, params, required) in controls.DECORATORS.items()})

#: Every lower-case keyword of the format.
KEYWORDS = (*COMPOSITES, *DECORATORS, "subtree", "state", "transition")

#: A param or subtree name: a Python identifier (a param becomes a keyword argument).
PARAM_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

#: How each keyword with a value reads, for "needs a value" messages.
EXAMPLES = {"subtree": "subtree: guards", "state": "state: {is: SEARCH, children: [...]}",
            "transition": "transition: SUSPECT"}
