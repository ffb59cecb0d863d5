# VARIANT of subtrees/failover.yaml with the routes reordered: return_to_search FIRST.
#
# Because the selector takes the first route that applies and return_to_search always
# applies, every FAILOVER now goes back to SEARCH: a candidate that failed verification is
# never switched for the next one directly (FAILOVER -> APPROACH never happens); the agent
# re-commits only through SEARCH -> SUSPECT, i.e. the next candidate must again be strong or
# persistent and be re-confirmed. Same leaves, same params; only the order differs.
#
# `extends` keeps the shipped file's params (one source of truth); only the root differs.
version: 1
name: failover_search_first
description: FAILOVER routes with return-to-search first (a reconfiguration example).
extends: ../subtrees/failover.yaml
root:
  selector:
    name: failover_routes
    children:
      - sequence:
          name: return_to_search
          children:
            - ReleaseCandidate
            - transition: {to: SEARCH, reason: return_to_search}
      - sequence:
          name: finish_docking
          children:
            - RecentlyVerifiedClose: {recent_steps: $recent_steps, r_close: $r_close}
            - FailoverBudgetLeft: {counter: dock_refreshes, budget: $dock_retries}
            - RefreshDockingPoint
            - BeginVerification
            - transition: {to: VERIFY, reason: finish_docking}
      - sequence:
          name: switch_candidate
          children:
            - FailoverBudgetLeft: {counter: switches, budget: $failover_budget}
            - SwitchToBestUnfrozen: {tau_itm: $commit_itm}
            - transition: {to: APPROACH, reason: switch_candidate}
