"""The ``consistnav-bt`` command.

Each subsystem adds its own subcommands through a ``register(subparsers)`` function in its
``cli`` module (``consistnav_bt.engine.tree.cli``, ``consistnav_bt.debug.cli``, ...), so this file
only dispatches. Exit codes: 0 ok, 1 invalid input, 2 usage.

No traceback, ever: an engine error prints its one-line message; anything unexpected prints
one line saying so (set ``CONSISTNAV_DEBUG=1`` to see the traceback when reporting a bug).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
from pathlib import Path

from consistnav_bt import __version__, paths
from consistnav_bt.errors import ConsistNavError, InputError

#: Modules that contribute subcommands, in the order they appear in ``--help``.
SUBCOMMAND_MODULES = (
    "consistnav_bt.engine.tree.cli",
    "consistnav_bt.debug.cli",
    "consistnav_bt.viewer.cli",
    "consistnav_bt.interop.cli",
    "consistnav_bt.sim.cli",
    "consistnav_bt.trials.cli",
    "consistnav_bt.trials.perception_cli",
    "consistnav_bt.demo",
)


class _Parser(argparse.ArgumentParser):
    """The parser of the command and of every subcommand (``add_subparsers`` makes them of
    this class): usage errors are one line and exit 2, and ``--home`` is accepted before or
    after the subcommand (``consistnav-bt --home D validate ...`` or ``... validate --home D``).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.add_argument("--home", metavar="DIR", default=argparse.SUPPRESS,
                          help="a folder with your own behaviours/, trees/ and scenes/ "
                               "(default: $CONSISTNAV_HOME)")

    def error(self, message: str) -> None:  # usage errors: one line, exit 2
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="consistnav-bt",
        description="ConsistNav-BT: YAML behaviour trees for the ConsistNav semantic executive.",
    )
    parser.add_argument("--version", action="version", version=f"consistnav-bt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in SUBCOMMAND_MODULES:
        if importlib.util.find_spec(name) is None:
            continue
        importlib.import_module(name).register(sub)
    return parser


def check_home(home: str | None) -> None:
    """Use ``home`` (``--home``), or ``$CONSISTNAV_HOME``; either must name a folder."""
    if home is not None:
        if not Path(home).is_dir():
            raise InputError(f"--home: {'not a folder' if Path(home).exists() else 'no such folder'}; "
                             f"give a folder holding your behaviours/, trees/ or scenes/",
                             home, code="bad-home")
        paths.set_home(home)
        return
    env = os.environ.get("CONSISTNAV_HOME")
    if env and not Path(env).is_dir():
        raise InputError("CONSISTNAV_HOME names no folder; set it to a folder holding your "
                         "behaviours/, trees/ or scenes/, or unset it", env, code="bad-home")


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return 2
        check_home(getattr(args, "home", None))
        return int(args.func(args) or 0)
    except ConsistNavError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # noqa: BLE001 - the promise is: no traceback, ever
        if os.environ.get("CONSISTNAV_DEBUG"):
            raise
        print(f"consistnav-bt: internal error: {type(exc).__name__}: {exc} "
              f"(set CONSISTNAV_DEBUG=1 for the traceback and report it)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
