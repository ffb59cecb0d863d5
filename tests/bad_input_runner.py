"""Runs bad-input cases through the command line in one process, for tests/test_bad_inputs.py.

Usage (the test starts it; it is not a user command)::

    python tests/bad_input_runner.py CASES.json RESULTS.jsonl

``CASES.json`` is a list of ``{"id": ..., "argv": [...]}``. Each case runs through
:func:`consistnav_bt.cli.main` with stderr captured, under a per-case alarm of
``CONSISTNAV_CASE_SECONDS`` (default 60) seconds; one JSON line per case is appended to
``RESULTS.jsonl`` and flushed before the next case starts, so if the process dies (the
address-space limit the test sets, a native crash) the test knows which case killed it.
Sharing one process keeps the corpus fast: the imports and the leaf registry load once.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import sys


class CaseTimeout(BaseException):
    """Raised by the alarm: BaseException, so no ``except Exception`` in the CLI eats it."""


def _alarm(signum, frame):
    raise CaseTimeout()


def run_case(argv: list[str], seconds: int) -> dict:
    from consistnav_bt import paths
    from consistnav_bt.cli import main

    err = io.StringIO()
    out = io.StringIO()
    result = {"code": None, "stderr": "", "problem": None}
    signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(seconds)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                result["code"] = main(argv)
            except SystemExit as exc:
                result["code"] = exc.code if isinstance(exc.code, int) else 2
    except CaseTimeout:
        result["problem"] = f"no answer within {seconds} s (a hang)"
    except MemoryError:
        result["problem"] = "MemoryError (a blow-up past the address-space limit)"
    except BaseException as exc:  # noqa: BLE001 - reported to the test, which fails the case
        result["problem"] = f"{type(exc).__name__} escaped main(): {exc}"
    finally:
        signal.alarm(0)
        paths.set_home(None)
    result["stderr"] = err.getvalue()
    return result


def main() -> int:
    cases_file, results_file = sys.argv[1], sys.argv[2]
    seconds = int(os.environ.get("CONSISTNAV_CASE_SECONDS", "60"))
    with open(cases_file, encoding="utf-8") as fh:
        cases = json.load(fh)
    with open(results_file, "a", encoding="utf-8") as out:
        for case in cases:
            out.write(json.dumps({"id": case["id"], "started": True}) + "\n")
            out.flush()
            result = run_case(case["argv"], seconds)
            out.write(json.dumps({"id": case["id"], **result}) + "\n")
            out.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
