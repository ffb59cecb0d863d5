"""Diagnostics: what the compiler says about a tree file, in the compilers' one-line form.

Every problem the engine finds in a tree file is a :class:`Diagnostic`::

    trees/bad.yaml:14:9: error[unknown-node]: no behaviour named 'AntiSpn'; did you mean 'AntiSpin'?

``LINE`` and ``COL`` are 1-based and point where the problem is written, in the file where
it is written (a subtree's own file for a problem inside a subtree). A problem with no place
in a file (a ``--set`` on the command line) has line 0 and prints without a position::

    <command line>: error[undefined-ref]: --set tau=0.2: no param named 'tau' in any tree file

The compiler collects every diagnostic of a run in a :class:`Diagnostics` list and raises
one :class:`TreeError` holding all of them, so a user fixes a file in one pass.

The generic parts (:class:`Diagnostic`, :class:`Diagnostics`, :func:`did_you_mean`,
:func:`one_line`, :data:`COMMAND_LINE`) live in :mod:`consistnav_bt.diagnostics`, shared
with suites and scene specs; this module keeps the tree format's error codes and
:class:`TreeError`, and re-exports the rest.
"""

from __future__ import annotations

from consistnav_bt.diagnostics import COMMAND_LINE, Diagnostic, DiagnosticError
from consistnav_bt.diagnostics import Diagnostics as _Diagnostics
from consistnav_bt.diagnostics import did_you_mean, one_line
from consistnav_bt.yaml_source import MAX_BYTES, MAX_DEPTH, MAX_NODES

__all__ = ["CODES", "COMMAND_LINE", "Diagnostic", "DiagnosticError", "Diagnostics", "TreeError",
           "did_you_mean", "one_line"]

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
    "file-not-found": "a tree file given to the compiler does not exist, cannot be read, or is "
                      "not a regular file (a directory, /dev/zero, a FIFO)",
    "yaml-too-large": f"the file passes a bound of the YAML reader: over {MAX_BYTES:,} bytes, "
                      f"more than {MAX_NODES:,} YAML nodes once aliases are expanded, or "
                      f"nested more than {MAX_DEPTH} levels deep",
    "leaf-init": "a leaf's constructor raised an error for these params",
    "behaviour-import": "a module of a behaviours/ folder failed to import",
    "behaviour-spec": "a leaf class declares invalid PARAMS, READS, WRITES or FORCES",
    "duplicate-behaviour": "two leaves of one name in the behaviours/ folders",
}


class TreeError(DiagnosticError):
    """A tree file (or its subtrees, or the behaviours it uses) has errors.

    ``str(error)`` is every diagnostic, one per line; :attr:`diagnostics` holds them.
    """


class Diagnostics(_Diagnostics):
    """The diagnostics of one compile run; :meth:`raise_if_errors` raises :class:`TreeError`."""

    error = TreeError


