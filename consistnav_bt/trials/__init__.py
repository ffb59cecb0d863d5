"""Trials, the public API: run a tree on a suite, and read and summarise the results.

The ``trial``, ``ablate`` and ``report`` commands are built on these, and so can a script::

    from consistnav_bt.trials import load_suite, run_trial, summarize

    suite = load_suite("smoke")                       # a path, or a name in scenes/suites/
    result = run_trial("trees/consistnav.yaml", suite, "runs/smoke", workers=2)
    print(result.summary["sr"], result.summary["spl"])
    again = summarize(result.records, tree="consistnav", suite=suite.name)   # the same summary

- :func:`load_suite` reads and checks a suite file (every problem at once, positioned);
- :func:`run_trial` plans the suite's episodes, runs them on the local pool or Ray,
  resumably, and writes ``episodes.jsonl``, ``summary.json`` and ``run.json``
  (:class:`TrialResult`: the folder, the summary, the records in plan order);
- :func:`summarize` turns records into SR, SPL and the six failure causes;
- :func:`load_run` reads a finished or partial results folder back (``run.json``, records);
- :func:`run_ablation` runs the Table 2 trees and the peers (``trees/peers/*.yaml``) on the
  same episodes at one commit and writes ``table2.md`` (what ``ablate`` does).

``docs/trials.md`` documents the suite format, the records, the causes and resuming. The
modules behind these (``suite``, ``plan``, ``runner``, ``backends``, ``store``, ``metrics``,
...) are imported when a name is first used, so importing one light module of this package
(``consistnav_bt.trials.record``, say) does not import the runner.
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> the module that defines it
_API = {
    "load_suite": "consistnav_bt.trials.suite",
    "Suite": "consistnav_bt.trials.suite",
    "SuiteError": "consistnav_bt.trials.suite",
    "run_trial": "consistnav_bt.trials.runner",
    "TrialResult": "consistnav_bt.trials.runner",
    "summarize": "consistnav_bt.trials.metrics",
    "load_run": "consistnav_bt.trials.store",
    "run_ablation": "consistnav_bt.trials.ablate",
}

__all__ = sorted(_API)


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'consistnav_bt.trials' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
