"""The state graph of a tree: which executive state can lead to which, read from the file.

The compiler collects two kinds of edges while it builds a tree:

``transition``
    a ``transition: TO`` node. Inside a ``state: {is: FROM}`` branch the edge is FROM -> TO
    (the innermost enclosing branch); outside any branch it is an edge from every state.
``forced``
    an edge a leaf declares it can force by itself (``FORCES`` / ``forced_edges(params)``,
    e.g. a stability guard that sends a committed state to FAILOVER). A "from any state"
    declaration inside a ``state:`` branch is narrowed to that branch's state.

:func:`analyse` then checks what the paper's executive needs of its state machine
(Sec. 3.4, the nominal chain and the failure loop) and reports ``state-graph`` errors:

1. SUCCESS is reachable from SEARCH (the initial state);
2. every state that has a ``state:`` branch is reachable from SEARCH (else the branch is dead);
3. every committed state (``Q_commit``) reachable from SEARCH has a route to FAILOVER or
   SEARCH (else a false candidate can hold the executive for ever).

Trees without any ``state:`` branch (the non-executive baseline) have no state graph, and
none of these checks apply.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from consistnav_bt.algo import states

TRANSITION = "transition"
FORCED = "forced"


@dataclass(frozen=True)
class Branch:
    """A ``state:`` branch as written: its state and place."""

    state: str
    file: str
    line: int
    col: int


@dataclass(frozen=True)
class EdgeOrigin:
    """Where an edge comes from: its kind (transition or forced), the node and its place."""

    kind: str
    node: str
    file: str
    line: int
    col: int


@dataclass
class StateGraph:
    """Edges between the seven states, with the nodes that create them.

    Attributes:
        edges: ``{(from, to)}``.
        origins: ``{(from, to): [EdgeOrigin, ...]}``, in tree order.
        branches: the ``state:`` branches, in tree order.
    """

    edges: set[tuple[str, str]] = field(default_factory=set)
    origins: dict[tuple[str, str], list[EdgeOrigin]] = field(default_factory=dict)
    branches: list[Branch] = field(default_factory=list)

    # -- building ---------------------------------------------------------------------------
    def add_edges(self, sources: frozenset[str] | set[str], to: str, origin: EdgeOrigin) -> None:
        for src in sorted(sources):
            if src == to:
                continue  # staying in a state is not an edge
            self.edges.add((src, to))
            self.origins.setdefault((src, to), []).append(origin)

    def add_branch(self, branch: Branch) -> None:
        self.branches.append(branch)

    # -- reading ----------------------------------------------------------------------------
    @property
    def has_states(self) -> bool:
        """True if the tree has at least one ``state:`` branch."""
        return bool(self.branches)

    @property
    def states_with_branches(self) -> set[str]:
        return {b.state for b in self.branches}

    def kinds(self, edge: tuple[str, str]) -> set[str]:
        return {o.kind for o in self.origins.get(edge, [])}

    def successors(self, state: str) -> set[str]:
        return {b for a, b in self.edges if a == state}

    def reachable(self, start: str) -> set[str]:
        """States reachable from ``start`` (``start`` included)."""
        seen, todo = {start}, [start]
        while todo:
            for nxt in self.successors(todo.pop()):
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        return seen


@dataclass(frozen=True)
class Finding:
    """One ``state-graph`` problem and the place to report it."""

    message: str
    file: str
    line: int
    col: int


def analyse(graph: StateGraph) -> list[Finding]:
    """The ``state-graph`` problems of a graph (empty for a tree without ``state:`` branches)."""
    if not graph.has_states:
        return []
    first = graph.branches[0]
    by_state: dict[str, Branch] = {}
    for b in graph.branches:
        by_state.setdefault(b.state, b)
    start = states.INITIAL
    reach = graph.reachable(start)
    out: list[Finding] = []
    if states.SUCCESS not in reach:
        out.append(Finding(
            f"SUCCESS is unreachable from {start}: from {start} the tree can only reach "
            f"{_names(reach)}; add the missing transition(s) of the chain "
            f"SEARCH -> SUSPECT -> APPROACH -> VERIFY -> FINAL_APPROACH -> SUCCESS",
            first.file, first.line, first.col))
    for state in states.STATES:
        b = by_state.get(state)
        if b is not None and state not in reach:
            out.append(Finding(
                f"the {state} branch can never run: no chain of transitions leads from "
                f"{start} to {state}", b.file, b.line, b.col))
    for state in states.STATES:
        if state not in states.Q_COMMIT or state not in reach:
            continue
        onward = graph.reachable(state)
        if not onward & {states.FAILOVER, states.SEARCH}:
            b = by_state.get(state, first)
            out.append(Finding(
                f"committed state {state} has no route to FAILOVER or SEARCH (it can reach "
                f"only {_names(onward)}): a false candidate would hold the executive",
                b.file, b.line, b.col))
    return out


def _names(group: set[str]) -> str:
    return ", ".join(s for s in states.STATES if s in group)
