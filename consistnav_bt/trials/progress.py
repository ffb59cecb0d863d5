"""The trial's progress bar: episodes done, elapsed, ETA, running SR and errors (rich).

It draws on stderr, so ``summary.json`` and any piped stdout stay clean; when stderr is
not a terminal rich prints nothing but the final state. A resumed run starts the bar at
the episodes already finished, and the ETA counts only the ones still to run.
"""

from __future__ import annotations

from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)

from consistnav_bt.trials.record import is_error


def running_sr(successes: int, valid: int) -> str:
    """The SR text of the bar: ``0.62`` or ``-`` before the first non-error episode."""
    return f"{successes / valid:.2f}" if valid else "-"


class TrialProgress:
    """``with TrialProgress(total, finished, label) as bar: bar.update(record)``."""

    def __init__(self, total: int, finished: list[dict] | None = None, label: str = "trial",
                 enabled: bool = True, console: Console | None = None):
        finished = finished or []
        self.total = total
        self.done = len(finished)
        self.errors = sum(is_error(r) for r in finished)
        self.successes = sum(bool(r.get("success")) for r in finished if not is_error(r))
        self.enabled = enabled
        self.label = label
        self._progress: Progress | None = None
        self._task = None
        self._console = console or Console(stderr=True)

    @property
    def valid(self) -> int:
        return self.done - self.errors

    def _fields(self) -> dict:
        return {"sr": running_sr(self.successes, self.valid), "errors": self.errors}

    def __enter__(self) -> "TrialProgress":
        if self.enabled:
            self._progress = Progress(
                TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                TextColumn("elapsed"), TimeElapsedColumn(), TextColumn("ETA"),
                TimeRemainingColumn(), TextColumn("SR {task.fields[sr]}  errors {task.fields[errors]}"),
                console=self._console, transient=False)
            self._progress.start()
            self._task = self._progress.add_task(self.label, total=self.total,
                                                 completed=self.done, **self._fields())
            # rich estimates speed from the advances it sees, so the resumed part does not
            # distort the ETA: reset the task's samples after seeding it with ``completed``.
            self._progress.reset(self._task, total=self.total, completed=self.done,
                                 **self._fields())
        return self

    def update(self, record: dict) -> None:
        """Count one finished episode."""
        self.done += 1
        if is_error(record):
            self.errors += 1
        elif record.get("success"):
            self.successes += 1
        if self._progress is not None:
            self._progress.update(self._task, advance=1, **self._fields())

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


class bar:
    """``with bar(total, "frames") as advance: advance(n)``: a plain rich progress bar on
    stderr (elapsed, ETA) for the long ``perception`` commands."""

    def __init__(self, total: int, unit: str, console: Console | None = None):
        self.total, self.unit = total, unit
        self._console = console or Console(stderr=True)
        self._progress: Progress | None = None

    def __enter__(self):
        self._progress = Progress(
            TextColumn(f"[bold]{self.unit}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("elapsed"), TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
            console=self._console, transient=False)
        self._progress.start()
        task = self._progress.add_task(self.unit, total=self.total)
        return lambda n=1: self._progress.update(task, advance=n)

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
