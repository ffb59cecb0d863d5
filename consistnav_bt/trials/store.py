"""The results folder of a trial: an append-only ``episodes.jsonl`` that survives a kill.

Layout of ``DIR``::

    .lock            held (flock) by the live run, with its pid (:mod:`~consistnav_bt.trials.lock`)
    run.json         what was run: definition, inputs and their digests, the run hash
                     (:mod:`~consistnav_bt.trials.identity`), and the resumes
    episodes.jsonl   one JSON line per finished episode, in the order they finished
    summary.json     written at the end (and rewritten by a resume)
    traces/          per-episode trajectories for `consistnav-bt render`
    snapshots/       per-episode tick snapshots (--snapshots failures|all)

**One live run per folder.** :meth:`ResultStore.open` takes the folder's lock first and
:meth:`ResultStore.close` releases it; a second run on a held folder is refused
(``error[run-locked]``, naming the holder's pid).

**Atomic appends.** :meth:`ResultStore.append` writes one whole line with a single
``write`` on a file opened ``O_APPEND``, then ``flush`` and ``fsync``, before the runner
counts the episode as done. A kill can therefore leave at most one *torn* last line (a
partial write). :meth:`ResultStore.open` reads the file back, drops such a torn last line
(truncating the file to the last complete line), and the runner skips every episode id that
is already there: nothing is lost (a torn episode runs again) and nothing is duplicated.
If an id appears twice anyway (two runs appending to one folder by hand), the first wins.
Every complete line is checked (:func:`~consistnav_bt.trials.record.check_record`): a
line of the wrong shape is refused with its line and column, never counted.

**Identity.** ``run.json`` holds the run's identity, and ``commit``, the commit of the code
it started at (:mod:`~consistnav_bt.trials.commit`; each resume adds its own to ``resumes``). A folder that already holds a run is
refused without ``--resume``. ``--resume`` with a different tree, suite, seed, ``--set`` or
episode function is refused; so is a resume whose inputs (tree files, leaf code, suite,
scene specs, package code), config or compiled params changed since the run started, with
one line naming the first change. ``--force-resume`` resumes anyway after such a change
(never after a definition change) and records it in ``run.json``'s ``resumes`` list, with
the changes and how many records came before; the identity in ``run.json`` becomes the new
one, the one later records were made with.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from consistnav_bt.errors import InputError
from consistnav_bt.outputs import check_output_dir
from consistnav_bt.trials import identity as ident
from consistnav_bt.trials.jsonpos import line_col, top_level_offsets
from consistnav_bt.trials.lock import LOCK_FILE, FolderLock
from consistnav_bt.trials.record import check_record

RUN_FILE = "run.json"
EPISODES_FILE = "episodes.jsonl"
SUMMARY_FILE = "summary.json"

#: Files of a run folder that do not make it "hold results" (the lock of a run that died
#: before writing run.json).
_BOOKKEEPING = {LOCK_FILE}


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
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError("the line is not UTF-8 text; fix or remove this line", str(path),
                             i + 1, exc.start + 1, code="bad-results") from None
        try:
            rec = json.loads(text)
        except ValueError as exc:
            if i == len(lines) - 1 and not tail:
                torn = True
                break
            col = getattr(exc, "colno", 1)
            msg = getattr(exc, "msg", str(exc))
            raise InputError(f"corrupt episode record (not JSON: {msg}); fix or remove this line",
                             str(path), i + 1, col, code="bad-results") from None
        problem = check_record(rec)
        if problem is not None:
            field, message = problem
            col = top_level_offsets(text).get(field, 0) + 1 if field else 1
            raise InputError(f"bad episode record: {message}; fix or remove this line",
                             str(path), i + 1, col, code="bad-record")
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
        self._lock: FolderLock | None = None

    @classmethod
    def open(cls, root: str | Path, identity: dict, resume: bool = False,
             force_resume: bool = False) -> "ResultStore":
        """Open ``root`` for a run with ``identity`` (:func:`consistnav_bt.trials.identity.build`).

        A new or empty folder starts a run. A folder holding a run needs ``resume`` and the
        same identity (``force_resume``: the same definition; see the module docstring);
        its finished records are read back (:attr:`records`). The folder is locked until
        :meth:`close`.
        """
        root = Path(root)
        resume = resume or force_resume
        if root.exists() and not root.is_dir():
            raise InputError(f"--out {root} is a file, not a folder", str(root), code="bad-out")
        run_file = root / RUN_FILE
        if resume and not root.is_dir():
            raise InputError(f"nothing to resume in {root}; run without --resume to start",
                             str(root), code="bad-resume")
        check_output_dir(root, "--out")
        lock = FolderLock(root).acquire()
        try:
            records = cls._prepare(root, run_file, identity, resume, force_resume)
        except BaseException:
            lock.release()
            raise
        store = cls(root, identity, records)
        store._lock = lock
        return store

    @staticmethod
    def _prepare(root: Path, run_file: Path, identity: dict, resume: bool,
                 force_resume: bool) -> list[dict]:
        occupied = any(p.name not in _BOOKKEEPING for p in root.iterdir())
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
            previous = read_run_file(run_file)
            different = ident.definition_changes(previous, identity)
            if different:
                key, option = different[0]
                raise InputError(
                    f"cannot resume: {root} was run with {key} {previous.get(key)!r}, "
                    f"not {identity.get(key)!r}; resume with the same {option}, or use "
                    f"another --out", str(run_file), code="bad-resume")
            changed = ident.changes(previous, identity)
            records = dedupe(read_jsonl(root / EPISODES_FILE, repair=True))
            history = list(previous.get("resumes") or [])
            if changed and not force_resume:
                more = (f" (and {len(changed) - 1} more: {'; '.join(changed[1:3])}"
                        f"{'; ...' if len(changed) > 3 else ''})" if len(changed) > 1 else "")
                raise InputError(f"cannot resume: {changed[0]}{more}; use a new --out or "
                                 f"--force-resume", str(run_file), code="bad-resume")
            history.append({"at": _now(), "pid": os.getpid(), "forced": bool(changed),
                            "records_before": len(records), "changes": changed,
                            "previous_run_hash": previous.get("run_hash"),
                            "commit": identity.get("commit"), "code": identity.get("code")})
            # the commit stays the one the run started at; each resume records its own
            write_json_atomic(run_file, {**(identity if changed else previous),
                                         "commit": previous.get("commit") or "unknown",
                                         "code": previous.get("code"),
                                         "started": previous.get("started"),
                                         "resumes": history})
        else:
            write_json_atomic(run_file, {**identity, "started": _now(), "resumes": []})
        for sub in ("traces", "snapshots"):
            (root / sub).mkdir(exist_ok=True)
        return records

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
        """Close ``episodes.jsonl`` and release the folder's lock (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._lock is not None:
            self._lock.release()
            self._lock = None


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


#: ``run.json`` keys a reader relies on, and what each must be.
_RUN_KEYS: dict[str, tuple[type, str]] = {"tree": (str, "a string (the tree's name)"),
                                          "suite": (str, "a string (the suite's name)")}


def read_run_file(path: str | Path) -> dict:
    """``run.json`` read and checked: a JSON object whose ``tree`` and ``suite`` are strings.

    Anything else (not JSON, an empty file, a list, ``"tree": 5``) is one positioned line,
    ``run.json:LINE:COL: error[bad-run]: ...``.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read {RUN_FILE}: {exc.strerror or exc}", str(path),
                         code="bad-run") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = line_col(data[:exc.start].decode("utf-8", "replace"), exc.start)
        raise InputError(f"{RUN_FILE} is not UTF-8 text", str(path), line, col,
                         code="bad-run") from None
    if not text.strip():
        raise InputError(f"{RUN_FILE} is empty; it holds the run's identity, written by "
                         f"'consistnav-bt trial': restore it, or run the trial again into a "
                         f"new --out", str(path), 1, 1, code="bad-run")
    try:
        run = json.loads(text)
    except ValueError as exc:
        raise InputError(f"{RUN_FILE} is not valid JSON ({getattr(exc, 'msg', exc)}); "
                         f"restore it, or run the trial again into a new --out", str(path),
                         getattr(exc, "lineno", 1), getattr(exc, "colno", 1),
                         code="bad-run") from None
    if not isinstance(run, dict):
        line, col = line_col(text, len(text) - len(text.lstrip()))
        raise InputError(f"{RUN_FILE} must be a JSON object (the run's identity), not "
                         f"{type(run).__name__}", str(path), line, col, code="bad-run")
    for key, (typ, wanted) in _RUN_KEYS.items():
        if key not in run:
            raise InputError(f"{RUN_FILE} lacks '{key}'; it must hold the run's {key} name",
                             str(path), 1, 1, code="bad-run")
        if not isinstance(run[key], typ):
            line, col = line_col(text, top_level_offsets(text).get(key, 0))
            raise InputError(f"{RUN_FILE}: '{key}' must be {wanted}, not "
                             f"{json.dumps(run[key])[:40]}", str(path), line, col, code="bad-run")
    return run


def load_run(root: str | Path) -> tuple[dict, list[dict]]:
    """``(run.json, records)`` of a finished or partial run folder, for reports."""
    root = Path(root)
    run_file = root / RUN_FILE
    if not run_file.is_file():
        raise InputError(f"{root} is not a trial folder (no {RUN_FILE})", str(root),
                         code="bad-results")
    run = read_run_file(run_file)
    return run, dedupe(read_jsonl(root / EPISODES_FILE))
