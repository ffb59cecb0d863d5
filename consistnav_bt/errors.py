"""The engine's own error types. Every message is one line naming the file, the place and the fix.

The command line prints ``str(error)`` and exits 1 for any :class:`ConsistNavError`; nothing
that a user's input can cause reaches them as a traceback.
"""

from __future__ import annotations


class ConsistNavError(Exception):
    """Base of every error a user's input can cause."""


class InputError(ConsistNavError):
    """A bad input file or value: ``FILE:LINE:COL: error[CODE]: message``.

    Args:
        message: what is wrong and how to fix it, one line.
        file: the file it is in (or None for a command-line value).
        line, col: 1-based position, when known.
        code: a short error code such as ``bad-suite`` (printed as ``error[code]``).
    """

    def __init__(self, message: str, file: str | None = None, line: int | None = None,
                 col: int | None = None, code: str = "input"):
        self.message = message
        self.file = file
        self.line = line
        self.col = col
        self.code = code
        super().__init__(self.format())

    def format(self) -> str:
        where = ""
        if self.file is not None:
            where = str(self.file)
            if self.line is not None:
                where += f":{self.line}"
                if self.col is not None:
                    where += f":{self.col}"
            where += ": "
        return f"{where}error[{self.code}]: {self.message}"
