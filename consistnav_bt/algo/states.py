"""The seven executive states of ConsistNav (paper Sec. 3.2, eq. for q_t; Sec. 3.4).

The nominal guarded chain, eq. (fse_transition)::

    SEARCH -> SUSPECT -> APPROACH -> VERIFY -> FINAL_APPROACH -> SUCCESS

and the failure loop, eq. (failure_route) and (failure_update)::

    Q_commit -> FAILOVER -> Q_return
    Q_commit = {SUSPECT, APPROACH, VERIFY, FINAL_APPROACH}
    Q_return = {SEARCH, APPROACH, VERIFY}
"""

from __future__ import annotations

SEARCH = "SEARCH"
SUSPECT = "SUSPECT"
APPROACH = "APPROACH"
VERIFY = "VERIFY"
FINAL_APPROACH = "FINAL_APPROACH"
FAILOVER = "FAILOVER"
SUCCESS = "SUCCESS"

#: All states, in the order of the nominal chain, then FAILOVER.
STATES: tuple[str, ...] = (SEARCH, SUSPECT, APPROACH, VERIFY, FINAL_APPROACH, SUCCESS, FAILOVER)

#: The initial state of every episode.
INITIAL = SEARCH

#: Committed states, eq. (failure_update): a candidate is being held or pursued.
Q_COMMIT: frozenset[str] = frozenset({SUSPECT, APPROACH, VERIFY, FINAL_APPROACH})

#: States FAILOVER may return to, eq. (failure_update).
Q_RETURN: frozenset[str] = frozenset({SEARCH, APPROACH, VERIFY})

#: Named state sets usable where a leaf declares the edges it can force
#: (see :meth:`consistnav_bt.engine.behaviour.Leaf.forced_edges`).
STATE_SETS: dict[str, frozenset[str]] = {
    "*": frozenset(STATES),
    "Q_commit": Q_COMMIT,
    "Q_return": Q_RETURN,
}


def expand(states: str | tuple[str, ...] | list[str] | frozenset[str]) -> frozenset[str]:
    """Expand a state, a state-set name (``*``, ``Q_commit``, ``Q_return``) or a collection."""
    if isinstance(states, str):
        if states in STATE_SETS:
            return STATE_SETS[states]
        return frozenset({states})
    out: set[str] = set()
    for s in states:
        out |= expand(s)
    return frozenset(out)
