"""The golden records: what the stack and two trees do on fixed episodes, to the byte.

A restructuring must not change behaviour; a change that does (on purpose: a faster stack,
a new noise model) regenerates the golden copy in the same commit and says so::

    .venv/bin/python tests/golden_records.py --write      # regenerate tests/data/golden/

The episodes are the whole ``smoke`` suite and the first 8 episodes of ``val`` (one in
each of 8 apartments), for ``trees/consistnav.yaml`` and
``trees/ablation/non_executive.yaml``: every field of every record but ``timings``.
``tests/test_golden_records.py`` runs the same trials and compares.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "golden" / "records.jsonl"
TREES = ("trees/consistnav.yaml", "trees/ablation/non_executive.yaml")
RUNS = (("smoke", None), ("val", 8))


def lines(workers: int = 2) -> list[str]:
    """One JSON line per record (``timings`` dropped), trees then suites in a fixed order."""
    from consistnav_bt.trials.runner import run_trial

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for tree in TREES:
            for suite, episodes in RUNS:
                folder = Path(tmp) / f"{Path(tree).stem}-{suite}"
                result = run_trial(ROOT / tree, suite, folder, episodes=episodes,
                                   workers=workers, progress=False)
                for record in result.records:
                    record = {k: v for k, v in record.items() if k != "timings"}
                    out.append(json.dumps({"tree": tree, "suite": suite, **record},
                                          sort_keys=True, separators=(",", ":")))
    return out


def main(argv: list[str]) -> int:
    if argv != ["--write"]:
        print(__doc__)
        return 2
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text("\n".join(lines()) + "\n")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main(sys.argv[1:]))
