# Ablation row 2 of the paper's Table 2: + Persistent Candidate Memory (PCM), no FSEC, no SAAC.
#
# Detections feed the full candidate memory (association, EMA position, asymmetric belief,
# consistency, priority, viable set - Sec. 3.3), but control is GREEDY: every step the top
# viable candidate by priority pi (among those whose ITM history is at least tau_itm)
# becomes the goal (the choice may change from one step to the next: no commitment, no
# verification, no failure loop), and the agent STOPs once it is
# docked beside it with enough confidence and support. Frontier search otherwise. No
# state: branches, hence no state graph.
version: 1
name: pcm
description: +PCM - greedy over ranked viable candidates, stop when docked and confident.
params:
  merge_radius: 0.75
  smoothing: 0.3
  alpha: 0.35
  beta: 0.5
  tau_c: 0.15
  tau_cons: 0.42
  r_stop: 0.28
  tau_conf: 0.30        # confidence c_hat needed to stop
  m_obs: 2              # target frames needed to stop (the baseline's "seen twice")
  tau_itm: 0.12         # only candidates whose ITM history is at least this become the goal (the gate's tau_itm)
  scan_turns: 12
subtrees:
  initial_scan: ../subtrees/initial_scan.yaml
root:
  sequence:
    name: step
    children:
      - Perceive
      - UpdateMaps
      - UpdateCandidateMemory: {merge_radius: $merge_radius, smoothing: $smoothing, alpha: $alpha,
                                beta: $beta, tau_c: $tau_c, tau_cons: $tau_cons}
      - GreedySelectCandidate: {tau_itm: $tau_itm}
      - TrackActiveCandidate
      - selector:
          name: scan_or_go
          children:
            - subtree: {ref: initial_scan, params: {turns: $scan_turns}}
            - sequence:
                name: go
                children:
                  - selector:
                      name: goal
                      children:
                        - CandidateSubgoal: {kind: approach}
                        - FrontierSubgoal
                        - RecoverySubgoal
                  - PlanAction
                  - GreedyStop: {r_stop: $r_stop, tau_conf: $tau_conf, m_obs: $m_obs}
      - EmitAction
