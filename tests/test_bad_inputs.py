"""The bad-input corpus: every file in ``tests/data/bad_inputs/`` is refused properly.

``tests/data/bad_inputs/cases.yaml`` lists each case: the file (relative to that folder;
a record case is a folder), the command line to run on it (``{file}`` is the case's path,
``{tmp}`` a fresh empty folder) and the error code its one line must carry. Every case
must give

- exit 1 (invalid input),
- exactly one line on stderr, ``FILE:LINE[:COL]: error[CODE]: message``, naming the file
  the problem is written in (the case's file, one of its folder, or one it includes) and a
  place in it,
- no traceback and no "internal error",

under a watchdog: the cases run in one child process (tests/bad_input_runner.py) whose
address space is capped at 2 GB, each case under a 60 s alarm, so a hang or a blow-up
fails its case (a guard, not a timing measurement: a well-behaved case needs a fraction of
a second). The corpus holds trees, suites, scene specs, snapshots and result folders.
"""

from __future__ import annotations

import json
import re
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "data" / "bad_inputs"
CASES = yaml.safe_load((CORPUS / "cases.yaml").read_text())
MEMORY_LIMIT = 2 * 1024 ** 3
LINE = re.compile(r"^(?P<file>.+?):(?P<line>\d+)(?::(?P<col>\d+))?: error\[(?P<code>[a-z0-9-]+)\]: \S.*$")


def case_id(case: dict) -> str:
    return case["file"]


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[str, dict]:
    """Every case's result, from as few runner processes as the cases allow (one, unless a
    case kills its process: then that case is failed and a new runner takes the rest)."""
    base = tmp_path_factory.mktemp("bad_inputs")
    todo = []
    for i, case in enumerate(CASES):
        tmp = base / f"case{i}"
        tmp.mkdir()
        path = CORPUS / case["file"]
        argv = [a.replace("{file}", str(path)).replace("{tmp}", str(tmp)) for a in case["argv"]]
        todo.append({"id": case_id(case), "argv": argv})
    got: dict[str, dict] = {}
    while todo:
        cases_file, results_file = base / "cases.json", base / "results.jsonl"
        cases_file.write_text(json.dumps(todo))
        results_file.write_text("")
        proc = subprocess.run([sys.executable, str(ROOT / "tests" / "bad_input_runner.py"),
                               str(cases_file), str(results_file)], cwd=ROOT,
                              preexec_fn=_limit_memory, capture_output=True, text=True,
                              timeout=60 * len(todo) + 60)
        started = None
        for line in results_file.read_text().splitlines():
            rec = json.loads(line)
            if rec.get("started"):
                started = rec["id"]
            else:
                got[rec["id"]] = rec
                started = None
        if started is not None:  # the process died inside this case
            got[started] = {"code": proc.returncode, "stderr": proc.stderr[-2000:],
                            "problem": f"the runner process died (exit {proc.returncode})"}
        todo = [c for c in todo if c["id"] not in got]
        if todo and started is None:  # ended without starting the rest: report, do not loop
            for c in todo:
                got[c["id"]] = {"code": None, "stderr": proc.stderr[-2000:],
                                "problem": "the runner stopped before this case"}
            todo = []
    return got


def test_the_corpus_is_large_and_covers_every_kind():
    kinds = {c["file"].split("/")[0] for c in CASES}
    assert {"trees", "suites", "specs", "snapshots", "records"} <= kinds
    assert len(CASES) >= 60
    assert len({case_id(c) for c in CASES}) == len(CASES)
    for c in CASES:
        assert (CORPUS / c["file"]).exists(), c["file"]


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_bad_input_is_one_positioned_line(results, case):
    r = results[case_id(case)]
    assert r["problem"] is None, r["problem"]
    err = r["stderr"]
    assert "Traceback" not in err and "internal error" not in err, err
    assert r["code"] == 1, f"exit {r['code']}: {err}"
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    m = LINE.match(lines[0])
    assert m, f"not FILE:LINE[:COL]: error[CODE]: ...: {lines[0]}"
    assert case["expect"] in lines[0], lines[0]
    # the line names the file the problem is written in: the case's own file, a file of its
    # folder (a record case), or a file it includes (a subtree, a suite's scene spec)
    named = Path(m["file"]).resolve()
    assert named.exists() and CORPUS.resolve() in named.parents, f"names {named}"
    assert int(m["line"]) >= 1
