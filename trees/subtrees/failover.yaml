# The failure loop's routes out of FAILOVER (paper Sec. 3.4, eq. failure_route:
# Q_commit -> FAILOVER -> Q_return, Q_return = {SEARCH, APPROACH, VERIFY}).
#
# Included inside the FAILOVER state: branch of trees/consistnav.yaml. The selector tries
# the routes IN THIS ORDER and takes the first that applies:
#   1. finish_docking   - the active candidate passed the verified gate recently and is close:
#                         new docking point, back to VERIFY;
#   2. switch_candidate - failover budget left and another viable (unfrozen) candidate:
#                         make the best one active, go to APPROACH;
#   3. return_to_search - otherwise: drop the commitment, back to frontier search.
# Reordering changes behaviour without code: put return_to_search first and every failure
# sends the agent back to SEARCH (which re-commits through SUSPECT if a strong candidate is
# left) instead of switching straight to the next candidate - see
# trees/variants/consistnav_search_first.yaml.
version: 1
name: failover
description: FAILOVER's three routes back to Q_return, tried in order.
params:
  recent_steps: 40      # route 1: the gate must have passed within this many steps
  r_close: 1.5          # route 1: docking point within this planner distance (m)
  dock_retries: 2       # route 1: at most this many docking-point refreshes per episode
  failover_budget: 3    # route 2: at most this many candidate switches per episode
  commit_itm: 0.12      # route 2: only to a candidate whose ITM history is at least this (0: any)
root:
  selector:
    name: failover_routes
    children:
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
      - sequence:
          name: return_to_search
          children:
            - ReleaseCandidate
            - transition: {to: SEARCH, reason: return_to_search}
