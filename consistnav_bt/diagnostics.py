"""Diagnostics: problems in an input file, in the compilers' one-line form, collected then reported.

Every problem the engine finds in a file a user wrote (a tree, a suite, a scene spec) is a
:class:`Diagnostic`::

    trees/bad.yaml:14:9: error[unknown-node]: no behaviour named 'AntiSpn'; did you mean 'AntiSpin'?

``LINE`` and ``COL`` are 1-based and point where the problem is written, in the file where
it is written. A problem with no place in a file (a ``--set`` on the command line) has line
0 and prints without a position::

    <command line>: error[undefined-ref]: --set tau=0.2: no param named 'tau' in any tree file

One error style everywhere: a reader *collects* every independent problem of a file in a
:class:`Diagnostics` list and raises them together as one :class:`DiagnosticError`, so a
user fixes a file in one pass. A check that depends on a value already reported as invalid
is skipped, not reported a second time.

>>> diags = Diagnostics()
>>> diags.add("s.yaml", 3, 5, "bad-suite", "seed must be a non-negative integer, not -1")
>>> diags.add("s.yaml", 3, 5, "bad-suite", "seed must be a non-negative integer, not -1")
>>> print(DiagnosticError(diags))
s.yaml:3:5: error[bad-suite]: seed must be a non-negative integer, not -1

This module is the base layer: it imports only the standard library and
:mod:`consistnav_bt.errors`.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import Iterable

from consistnav_bt.errors import ConsistNavError, InputError

#: The file name of diagnostics about command-line values (``--set``).
COMMAND_LINE = "<command line>"


@dataclass(frozen=True)
class Diagnostic:
    """One problem: where it is written, its code and a one-line message.

    Args:
        file: the file as the user named it (or :data:`COMMAND_LINE`).
        line, col: 1-based position; 0 when the problem has no place in a file.
        code: a short error code such as ``unknown-node`` or ``bad-suite``.
        message: what is wrong, and how to fix it when that is not obvious.
        severity: ``"error"`` or ``"warning"`` (a warning does not change the exit code).
    """

    file: str
    line: int
    col: int
    code: str
    message: str
    severity: str = "error"

    def __str__(self) -> str:
        where = self.file if self.line <= 0 else f"{self.file}:{self.line}:{max(self.col, 1)}"
        return f"{where}: {self.severity}[{self.code}]: {one_line(self.message)}"

    @property
    def is_error(self) -> bool:
        return self.severity == "error"


def one_line(text: str) -> str:
    """``text`` with line breaks and other control characters escaped, so a diagnostic stays
    one line even when it quotes a name the user wrote with a newline in it."""
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


class DiagnosticError(ConsistNavError):
    """An input has errors: ``str(error)`` is every diagnostic, one per line.

    :attr:`diagnostics` holds them, in the order they were found.
    """

    def __init__(self, diagnostics: Iterable[Diagnostic]):
        self.diagnostics: list[Diagnostic] = list(diagnostics)
        # Exception's own init, not the next class in the MRO: a subclass that is also an
        # InputError (DiagnosticInputError) sets InputError's attributes itself.
        Exception.__init__(self, "\n".join(str(d) for d in self.diagnostics))


class DiagnosticInputError(DiagnosticError, InputError):
    """A :class:`DiagnosticError` that is also an :class:`~consistnav_bt.errors.InputError`.

    For readers whose callers catch ``InputError`` (suites, scene specs): ``str(error)`` is
    every diagnostic, one per line, and ``file``, ``line``, ``col``, ``code`` and ``message``
    are those of the first error (``line``/``col`` None when it has no place in a file).
    """

    def __init__(self, diagnostics: Iterable[Diagnostic]):
        items = list(diagnostics)
        first = next((d for d in items if d.is_error), items[0] if items else None)
        self.message = first.message if first else ""
        self.file = first.file if first else None
        self.line = first.line if first and first.line > 0 else None
        self.col = (max(first.col, 1) if self.line is not None else None) if first else None
        self.code = first.code if first else "input"
        DiagnosticError.__init__(self, items)

    def format(self) -> str:
        return str(self)


class Diagnostics:
    """An ordered, duplicate-free collection of diagnostics for one run of a reader.

    :meth:`raise_if_errors` raises :attr:`error` (a :class:`DiagnosticError` subclass) with
    all of them; a reader sets the class it raises, e.g. ``Diagnostics(SuiteError)``.
    """

    error: type[DiagnosticError] = DiagnosticError

    def __init__(self, error: type[DiagnosticError] | None = None) -> None:
        self._items: list[Diagnostic] = []
        self._seen: set[Diagnostic] = set()
        if error is not None:
            self.error = error

    def add(self, file: str, line: int, col: int, code: str, message: str,
            severity: str = "error") -> None:
        self.append(Diagnostic(str(file), int(line), int(col), code, message, severity))

    def append(self, diagnostic: Diagnostic) -> None:
        if diagnostic not in self._seen:
            self._seen.add(diagnostic)
            self._items.append(diagnostic)

    def extend(self, diagnostics: Iterable[Diagnostic]) -> None:
        for d in diagnostics:
            self.append(d)

    @property
    def has_errors(self) -> bool:
        return any(d.is_error for d in self._items)

    @property
    def error_count(self) -> int:
        return sum(d.is_error for d in self._items)

    def __iter__(self):
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def raise_if_errors(self) -> None:
        if self.has_errors:
            raise self.error(self._items)


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """``"; did you mean 'X'?"`` for the closest candidate, or ``""`` (difflib ratio >= 0.6)."""
    pool = sorted(set(candidates))
    close = difflib.get_close_matches(word, pool, n=1, cutoff=0.6)
    if not close:
        lowered = {c.lower(): c for c in pool}
        close = [lowered[word.lower()]] if word.lower() in lowered else []
    return f"; did you mean '{close[0]}'?" if close else ""
