# A toy executive: the seven ConsistNav states as state: branches, with py_trees' standard
# leaves standing in for the real predicates. It shows state branches, transitions, a
# failure loop and a subtree with params; it ticks without a simulator:
#   consistnav-bt graph trees/examples/state_machine.yaml
#   consistnav-bt show trees/examples/state_machine.yaml
# Each state waits a few ticks (TickCounter), then moves on; VERIFY confirms every second
# time (SuccessEveryN) and otherwise falls back to FAILOVER, which returns to SEARCH.
version: 1
name: state_machine
description: The seven executive states driven by standard leaves (a demo and a benchmark).
params:
  dwell: 2            # ticks spent in each state before its transition
subtrees:
  wait_then: wait_then.yaml
root:
  selector:
    name: executive
    children:
      - state:
          is: SEARCH
          children:
            - subtree: {ref: wait_then, params: {ticks: $dwell, next: SUSPECT}}
      - state:
          is: SUSPECT
          children:
            - subtree: {ref: wait_then, params: {ticks: $dwell, next: APPROACH}}
      - state:
          is: APPROACH
          children:
            - subtree: {ref: wait_then, params: {ticks: $dwell, next: VERIFY}}
      - state:
          is: VERIFY
          children:
            - selector:
                name: confirm_or_fail
                children:
                  - sequence:
                      name: confirmed
                      children:
                        - SuccessEveryN: {n: 2}
                        - transition: {to: FINAL_APPROACH, reason: confirmed}
                  - transition: {to: FAILOVER, reason: not_confirmed}
      - state:
          is: FINAL_APPROACH
          children:
            - selector:
                name: dock_or_fail
                children:
                  - subtree: {ref: wait_then, params: {ticks: $dwell, next: SUCCESS}}
                  - transition: {to: FAILOVER, reason: docking_failed}
      - state:
          is: FAILOVER
          children:
            - transition: {to: SEARCH, reason: failover}
      - state:
          is: SUCCESS
          children: [Success]
