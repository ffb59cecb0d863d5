"""Diagnostics: what the compiler says about a tree file, in the compilers' one-line form.

Every problem the engine finds in a tree file is a :class:`Diagnostic`::

    trees/bad.yaml:14:9: error[unknown-node]: no behaviour named 'AntiSpn'; did you mean 'AntiSpin'?

``LINE`` and ``COL`` are 1-based and point where the problem is written, in the file where
it is written (a subtree's own file for a problem inside a subtree). A problem with no place
in a file (a ``--set`` on the command line) has line 0 and prints without a position::

    <command line>: error[undefined-ref]: --set tau=0.2: no param named 'tau' in any tree file

The compiler collects every diagnostic of a run in a :class:`Diagnostics` list and raises
one :class:`TreeError` holding all of them, so a user fixes a file in one pass.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import Iterable

from consistnav_bt.errors import ConsistNavError

#: The file name of diagnostics about command-line values (``--set``).
COMMAND_LINE = "<command line>"

#: Every error code of TREE_FORMAT.md, plus the registry's own (behaviour folders).
CODES: dict[str, str] = {
    "yaml-syntax": "the file is not valid YAML",
    "version": "version missing or not 1",
    "missing-key": "name or root missing, or a required node key or leaf param missing",
    "unknown-key": "a key the format does not know, at the top level or inside a node",
    "unknown-node": "no registered behaviour, composite or decorator of that name",
    "unknown-param": "a param the leaf does not declare",
    "param-type": "a value of the wrong type",
    "param-value": "a value outside the declared range or choices",
    "undefined-ref": "$name or --set name= with no such param in scope",
    "subtree-not-found": "a subtree: name not declared, or its file missing",
    "subtree-cycle": "subtrees that include each other",
    "bad-structure": "a node of the wrong shape (children on a leaf, a decorator without "
                     "exactly one child, an empty composite, a list where a node is expected, "
                     "a mapping node with several keys, a duplicate key)",
    "unknown-state": "a state or transition target that is not one of the seven",
    "duplicate-state": "two state: branches for the same state under one selector",
    "state-graph": "the states and transitions fail the static analysis",
    "file-not-found": "a tree file given to the compiler does not exist or cannot be read",
    "leaf-init": "a leaf's constructor raised an error for these params",
    "behaviour-import": "a module of a behaviours/ folder failed to import",
    "behaviour-spec": "a leaf class declares invalid PARAMS, READS, WRITES or FORCES",
    "duplicate-behaviour": "two leaves of one name in the behaviours/ folders",
}


@dataclass(frozen=True)
class Diagnostic:
    """One problem: where it is written, its code and a one-line message.

    Args:
        file: the file as the user named it (or :data:`COMMAND_LINE`).
        line, col: 1-based position; 0 when the problem has no place in a file.
        code: one of :data:`CODES`.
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


class TreeError(ConsistNavError):
    """A tree file (or its subtrees, or the behaviours it uses) has errors.

    ``str(error)`` is every diagnostic, one per line; :attr:`diagnostics` holds them.
    """

    def __init__(self, diagnostics: Iterable[Diagnostic]):
        self.diagnostics: list[Diagnostic] = list(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


class Diagnostics:
    """An ordered, duplicate-free collection of diagnostics for one compile run."""

    def __init__(self) -> None:
        self._items: list[Diagnostic] = []
        self._seen: set[Diagnostic] = set()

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

    def __iter__(self):
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def raise_if_errors(self) -> None:
        if self.has_errors:
            raise TreeError(self._items)


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """``"; did you mean 'X'?"`` for the closest candidate, or ``""`` (difflib ratio >= 0.6)."""
    pool = sorted(set(candidates))
    close = difflib.get_close_matches(word, pool, n=1, cutoff=0.6)
    if not close:
        lowered = {c.lower(): c for c in pool}
        close = [lowered[word.lower()]] if word.lower() in lowered else []
    return f"; did you mean '{close[0]}'?" if close else ""
