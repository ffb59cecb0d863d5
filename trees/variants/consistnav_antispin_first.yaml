# VARIANT of trees/consistnav.yaml: the full tree with AntiSpin as the first guard (see stability_guards_antispin_first.yaml).
# The same leaves as the shipped tree with their default params; only one subtree differs,
# so the difference in behaviour is the reordering alone. Compare with:
#   consistnav-bt graph trees/variants/consistnav_antispin_first.yaml
version: 1
name: consistnav_antispin_first
description: ConsistNav variant - antispin_first.
subtrees:
  initial_scan: ../subtrees/initial_scan.yaml
  executive: ../subtrees/executive.yaml
  failover: ../subtrees/failover.yaml
  guards: stability_guards_antispin_first.yaml
root:
  sequence:
    name: step
    children:
      - Perceive
      - UpdateMaps
      - UpdateCandidateMemory
      - TrackActiveCandidate
      - selector:
          name: scan_or_execute
          children:
            - subtree: initial_scan
            - sequence:
                name: execute
                children:
                  - selector:
                      name: fsec
                      children:
                        - subtree: executive
                        - state:
                            is: FAILOVER
                            children:
                              - CountFailover
                              - subtree: failover
                              - selector:
                                  name: failover_subgoal
                                  children:
                                    - CandidateSubgoal: {kind: approach}
                                    - RecoverySubgoal
                  - PlanAction
                  - FaceCandidateAtDock                    # VERIFY at the docking point: hold, face the candidate
                  - StopOnSuccess
                  - subtree: guards
      - EmitAction
