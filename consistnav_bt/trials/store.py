"""The results folder of a trial: an append-only ``episodes.jsonl`` that survives a kill.

Layout of ``DIR``::

    run.json         what was run: tree, suite, seed, overrides (checked on --resume)
    episodes.jsonl   one JSON line per finished episode, in the order they finished
    summary.json     written at the end (and rewritten by a resume)
    traces/          per-episode trajectories for `consistnav-bt render`
    snapshots/       per-episode tick snapshots (--snapshots failures|all)

**Atomic appends.** :meth:`ResultStore.append` writes one whole line with a single
``write`` on a file opened ``O_APPEND``, then ``flush`` and ``fsync``, before the runner
counts the episode as done. A kill can therefore leave at most one *torn* last line (a
partial write). :meth:`ResultStore.open` reads the file back, drops such a torn last line
(truncating the file to the last complete line), and the runner skips every episode id that
is already there: nothing is lost (a torn episode runs again) and nothing is duplicated.
If an id appears twice anyway (two runs appending to one folder by hand), the first wins.

**Identity.** ``run.json`` holds the tree, the suite and the seed. A folder that already holds
a run is refused without ``--resume``; ``--resume`` with a different tree, suite, seed or
``--set`` is refused too, each with a one-line message saying what to do.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from consistnav_bt.errors import InputError

RUN_FILE = "run.json"
EPISODES_FILE = "episodes.jsonl"
SUMMARY_FILE = "summary.json"

#: The ``run.json`` keys a resumed run must match, and the option that sets each.
IDENTITY_KEYS: dict[str, str] = {
    "tree": "--tree", "tree_digest": "--tree (the file changed since)",
    "suite": "--suite", "suite_digest": "--suite (the file changed since)",
    "seed": "--seed", "overrides": "--set",
}


def write_json_atomic(path: Path, data: object) -> None:
    """Write JSON to ``path`` through a temporary file and ``os.replace`` (never half a file)."""
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=2, sort_keys=False)
        fh.write("\n")
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def read_jsonl(path: Path, repair: bool = False) -> list[dict]:
    """The records of an ``episodes.jsonl``; a torn last line is dropped.

    With ``repair``, the file is also truncated to its last complete line. A bad line that
    is *not* the last one is corruption, not a kill: it raises a positioned InputError.
    """
    if not path.exists():
        return []
    data = path.read_bytes()
    lines = data.split(b"\n")
    # After the final b"\n" split leaves b""; anything else there is a line without its
    # newline, which a kill mid-write can leave.
    tail = lines.pop()
    records: list[dict] = []
    good_bytes = 0
    torn = bool(tail.strip())
    for i, raw in enumerate(lines):
        if not raw.strip():
            good_bytes += len(raw) + 1
            continue
        try:
            rec = json.loads(raw)
            if not isinstance(rec, dict) or "episode_id" not in rec:
                raise ValueError("not an episode record")
        except ValueError as exc:
            if i == len(lines) - 1 and not tail:
                torn = True
                break
            raise InputError(f"corrupt episode record ({exc}); fix or remove this line",
                             str(path), i + 1, 1, code="bad-results") from None
        records.append(rec)
        good_bytes += len(raw) + 1
    if torn and repair:
        with open(path, "r+b") as fh:
            fh.truncate(good_bytes)
            fh.flush()
            os.fsync(fh.fileno())
    return records


def dedupe(records: list[dict]) -> list[dict]:
    """Keep the first record of each episode id."""
    seen: set[str] = set()
    out = []
    for r in records:
        if r["episode_id"] not in seen:
            seen.add(r["episode_id"])
            out.append(r)
    return out


class ResultStore:
    """An open results folder (see the module docstring)."""

    def __init__(self, root: Path, identity: dict, records: list[dict]):
        self.root = root
        self.identity = identity
        self.records = records
        self._ids = {r["episode_id"] for r in records}
        self._fd: int | None = None

    @classmethod
    def open(cls, root: str | Path, identity: dict, resume: bool = False) -> "ResultStore":
        """Open ``root`` for a run with ``identity`` (the ``run.json`` content).

        A new or empty folder starts a run. A folder holding a run needs ``resume`` and the
        same identity; its finished records are read back (:attr:`records`).
        """
        root = Path(root)
        if root.exists() and not root.is_dir():
            raise InputError(f"--out {root} is a file, not a folder", str(root), code="bad-out")
        occupied = root.is_dir() and any(root.iterdir())
        run_file = root / RUN_FILE
        if occupied and not resume:
            raise InputError(f"output folder {root} already holds results; use --resume to "
                             f"continue that run, or another --out", str(root), code="out-exists")
        if resume and not run_file.is_file():
            if occupied:
                raise InputError(f"{root} holds no trial to resume (no {RUN_FILE}); "
                                 f"use another --out", str(root), code="bad-resume")
            raise InputError(f"nothing to resume in {root}; run without --resume to start",
                             str(root), code="bad-resume")
        records: list[dict] = []
        if resume:
            try:
                previous = json.loads(run_file.read_text(encoding="utf-8"))
            except ValueError as exc:
                raise InputError(f"unreadable {RUN_FILE} ({exc})", str(run_file),
                                 code="bad-resume") from None
            for key, option in IDENTITY_KEYS.items():
                if previous.get(key) != identity.get(key):
                    raise InputError(
                        f"cannot resume: {root} was run with {key} {previous.get(key)!r}, "
                        f"not {identity.get(key)!r}; resume with the same {option}, or use "
                        f"another --out", str(run_file), code="bad-resume")
            records = dedupe(read_jsonl(root / EPISODES_FILE, repair=True))
        else:
            root.mkdir(parents=True, exist_ok=True)
            write_json_atomic(run_file, identity)
        for sub in ("traces", "snapshots"):
            (root / sub).mkdir(exist_ok=True)
        return cls(root, identity, records)

    @property
    def episodes_path(self) -> Path:
        return self.root / EPISODES_FILE

    def finished_ids(self) -> set[str]:
        """Ids of the episodes already in ``episodes.jsonl``."""
        return set(self._ids)

    def append(self, record: dict) -> None:
        """Append one record as one line: a single write, then flush and fsync."""
        if record["episode_id"] in self._ids:
            return
        line = (json.dumps(record, separators=(",", ":")) + "\n").encode("utf-8")
        if self._fd is None:
            self._fd = os.open(self.episodes_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        view = memoryview(line)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        os.fsync(self._fd)
        self.records.append(record)
        self._ids.add(record["episode_id"])

    def write_summary(self, summary: dict) -> Path:
        """Write ``summary.json`` atomically."""
        path = self.root / SUMMARY_FILE
        write_json_atomic(path, summary)
        return path

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def load_run(root: str | Path) -> tuple[dict, list[dict]]:
    """``(run.json, records)`` of a finished or partial run folder, for reports."""
    root = Path(root)
    run_file = root / RUN_FILE
    if not run_file.is_file():
        raise InputError(f"{root} is not a trial folder (no {RUN_FILE})", str(root),
                         code="bad-results")
    run = json.loads(run_file.read_text(encoding="utf-8"))
    return run, dedupe(read_jsonl(root / EPISODES_FILE))
