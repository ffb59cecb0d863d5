# Ablation row 3 of the paper's Table 2: + PCM + FSEC, WITHOUT the SAAC guards.
#
# The full candidate memory and the seven-state executive with its guarded chain and
# failure loop (subtrees/executive.yaml, subtrees/failover.yaml), but no stability guards:
# nothing bounds pure turns, detects stalls (only the executive's own progress-saturation
# and state timeouts end a stuck pursuit), or runs bounded recoveries. STOP is still only
# proposed in SUCCESS (StopOnSuccess), which the gate guards; there is no VerifiedStop to
# intercept a STOP from elsewhere. The full tree (trees/consistnav.yaml) is the fourth row.
version: 1
name: pcm_fsec
description: +PCM +FSEC - the executive without the stability guards.
params:
  merge_radius: 0.75
  smoothing: 0.3
  alpha: 0.35
  beta: 0.5
  tau_c: 0.15
  tau_cons: 0.42
  r_v: 0.8
  r_stop: 0.28
  tau_conf: 0.30
  tau_itm: 0.12
  m_obs: 3
  failover_budget: 3
  scan_turns: 12
subtrees:
  initial_scan: ../subtrees/initial_scan.yaml
  executive: ../subtrees/executive.yaml
  failover: ../subtrees/failover.yaml
root:
  sequence:
    name: step
    children:
      - Perceive
      - UpdateMaps
      - UpdateCandidateMemory: {merge_radius: $merge_radius, smoothing: $smoothing, alpha: $alpha,
                                beta: $beta, tau_c: $tau_c, tau_cons: $tau_cons}
      - TrackActiveCandidate
      - selector:
          name: scan_or_execute
          children:
            - subtree: {ref: initial_scan, params: {turns: $scan_turns}}
            - sequence:
                name: execute
                children:
                  - selector:
                      name: fsec
                      children:
                        - subtree:
                            ref: executive
                            params: {r_v: $r_v, r_stop: $r_stop, tau_conf: $tau_conf, tau_itm: $tau_itm,
                                     m_obs: $m_obs}
                        - state:
                            is: FAILOVER
                            children:
                              - CountFailover
                              - subtree: {ref: failover, params: {failover_budget: $failover_budget}}
                              - selector:
                                  name: failover_subgoal
                                  children:
                                    - CandidateSubgoal: {kind: approach}
                                    - RecoverySubgoal
                  - PlanAction
                  - FaceCandidateAtDock: {r_hold: $r_stop}   # VERIFY at the docking point: hold, face the candidate
                  - StopOnSuccess
      - EmitAction
