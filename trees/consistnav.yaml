# ConsistNav, the full executive (paper Table 2, last row: PCM + FSEC + SAAC).
#
# One tick is one step: perceive, map, fold detections into the Persistent Candidate Memory
# (Sec. 3.3), track the active candidate's docking point, then - after the 12-turn initial
# scan - the Finite-State Executive Controller (Sec. 3.4) writes the subgoal of its intent,
# the planner proposes an action, StopOnSuccess proposes STOP in SUCCESS only, and the
# Stability-Aware Action Control guards (Sec. 3.5) correct it before it is emitted.
#
# Every threshold of the executive is a param below (override with --set NAME=VALUE); the
# reasons for each value are in docs/executive.md. Paper values are marked (paper).
#   consistnav-bt validate trees/consistnav.yaml
#   consistnav-bt graph trees/consistnav.yaml
version: 1
name: consistnav
description: Full ConsistNav executive (PCM + FSEC + SAAC) over the fixed stack.
params:
  # --- Persistent Candidate Memory (Sec. 3.3) ---
  merge_radius: 0.75    # r_m (m): projection error + large objects' shifting centroids, below chair spacing x 1.2
  smoothing: 0.3        # lambda of eq. (position_update) (paper)
  alpha: 0.35           # eq. (belief_update): 3 frames at score 0.8 reach the high tier
  beta: 0.5             # eq. (belief_update): one verify failure -> phi 0.5, two saturate it
  w_c: 0.35             # eq. (consistency) weights: positives sum to 1, so s needs all cues
  w_r: 0.25             #   target ratio m+/(m+ + m-)
  w_o: 0.20             #   repeated support min(1, m+/6)
  w_iota: 0.20          #   ITM history
  w_f: 0.50             #   failure penalty phi: one failure costs 0.25 of s
  tau_c: 0.15           # eq. (viable_candidates): confidence floor (paper)
  tau_cons: 0.42        # eq. (viable_candidates): consistency floor (paper)
  cooldown: 40          # u = t + cooldown after a failure (steps)
  # --- docking point and eq. (subgoal) ---
  dock_r_min: 0.5       # docking ring around mu (m), ApexNav's 0.5-0.85 m
  dock_r_max: 0.85
  lambda_v: 1.0         # eq. (subgoal): penalty of a visited (abandoned) subgoal region (m)
  lambda_f: 2.0         # eq. (subgoal): penalty of a failed region (m)
  lambda_side: 2.0      # eq. (subgoal) + a docking point on the far side of mu from where it was seen (m)
  # --- FSEC (Sec. 3.4) ---
  tau_strong: 0.5       # strong top candidate (SEARCH -> SUSPECT) / strong on stall
  m_persist: 2          # persistent top candidate: seen in 2 frames
  k_rank: 4             # stable rank: 4 steps at the top
  r_v: 0.8              # eq. (approach_to_verify): r_v (paper)
  r_extra: 0.4          # eq. (approach_to_verify): r_extra
  n_verify: 40          # eq. (approach_to_verify): N_verify (steps of approach)
  patience: 45          # APPROACH -> VERIFY on saturated progress: > K_s + 2 B_r, so the guards act first
  r_stop: 0.28          # eq. (verified_gate): r_stop (paper)
  tau_conf: 0.30        # eq. (verified_gate): tau_conf (paper)
  m_obs: 3              # eq. (verified_gate): M_obs
  tau_itm: 0.12         # eq. (verified_gate): tau_itm (paper)
  dominance: view       # eq. (verified_gate)'s m+ > m- over the current view's window (episode: the paper's counts)
  commit_itm: 0.12      # commit (SEARCH -> SUSPECT, failover switch) only to a candidate whose ITM
                        #   history is at least the gate's tau_itm: it could not pass the gate otherwise
  last_resort_turns: 1.5   # not in the paper: when the budget has margin + turns * d / 0.25 steps left,
  last_resort_margin: 20   #   go back to the best hypothesis docked at (d m away) and stop there
  verify_budget: 30     # steps one verification view may take (reach the viewpoint, look)
  views: 3              # VERIFY from up to 3 viewpoints (the docking point first), ...
  looks: 8              # ... 8 steps facing the candidate at each, ...
  blank_looks: 2        # ... a view whose looks show (almost) no valid depth twice in a row
                        #   faces a wall, not the candidate: it ends at once (0: off)
  view_change_deg: 90   # ... each at least 90 deg round the candidate from the others, ...
  view_r_min: 0.9       # ... 0.9-1.3 m from its centre: beside a chair the depth camera
  view_r_max: 1.3       #     (>= 0.5 m) does not see it, ...
  view_max_path: 3.0    # ... and at most 3 m away by the planner (farther is behind a wall)
  revisit_after: 100    # SEARCH with no frontier left goes back to where the target was seen,
                        #   to candidates the agent has not been near for this many steps
  lambda_r: 0.3         # SEARCH after a rejection: a frontier within reject_radius of a failed
  reject_radius: 2.0    #   region scores 0.3 less (= 10 m of detour): somewhere new first
  recent_steps: 40      # failover route 1: verified within this many steps ...
  r_close: 1.5          # ... and docking point within this (m): finish docking
  failover_budget: 3    # failover route 2: candidate switches per episode
  # --- SAAC (Sec. 3.5) ---
  k_s: 12               # K_s: stall after 12 steps without progress
  eps_d: 0.1            # eps_d (m): d_best must improve by this
  delta_move: 0.1       # delta_move (m): less is no translation
  b_r: 12               # B_r: escape budget (steps)
  b_spin: 6             # B_spin: pure turns in a row (a half turn)
  margin: 0.5           # minimum translation margin of the anti-spin subgoal (m)
  scan_turns: 12        # the initial 360-degree scan
subtrees:
  initial_scan: subtrees/initial_scan.yaml
  executive: subtrees/executive.yaml
  failover: subtrees/failover.yaml
  guards: subtrees/stability_guards.yaml
root:
  sequence:
    name: step
    children:
      - Perceive
      - UpdateMaps
      - UpdateCandidateMemory:
          merge_radius: $merge_radius
          smoothing: $smoothing
          alpha: $alpha
          beta: $beta
          w_c: $w_c
          w_r: $w_r
          w_o: $w_o
          w_iota: $w_iota
          w_f: $w_f
          tau_c: $tau_c
          tau_cons: $tau_cons
          cooldown: $cooldown
      - TrackActiveCandidate: {dock_r_min: $dock_r_min, dock_r_max: $dock_r_max, eps_d: $eps_d,
                               lambda_v: $lambda_v, lambda_f: $lambda_f, lambda_side: $lambda_side}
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
                        - subtree:                 # SEARCH ... SUCCESS
                            ref: executive
                            params: {tau_strong: $tau_strong, m_persist: $m_persist, k_rank: $k_rank,
                                     r_v: $r_v, r_extra: $r_extra, n_verify: $n_verify, patience: $patience,
                                     r_stop: $r_stop,
                                     tau_conf: $tau_conf, m_obs: $m_obs, tau_itm: $tau_itm, dominance: $dominance,
                                     verify_budget: $verify_budget, views: $views, looks: $looks, blank_looks: $blank_looks,
                                     view_change_deg: $view_change_deg, view_r_min: $view_r_min,
                                     view_r_max: $view_r_max, view_max_path: $view_max_path,
                                     revisit_after: $revisit_after,
                                     lambda_r: $lambda_r, reject_radius: $reject_radius,
                                     commit_itm: $commit_itm, last_resort_turns: $last_resort_turns,
                                     last_resort_margin: $last_resort_margin}
                        - state:                   # the failure loop's hub
                            is: FAILOVER
                            children:
                              - CountFailover
                              - subtree:
                                  ref: failover
                                  params: {recent_steps: $recent_steps, r_close: $r_close,
                                           failover_budget: $failover_budget, commit_itm: $commit_itm}
                              - selector:          # the subgoal of the state just entered
                                  name: failover_subgoal
                                  children:
                                    - CandidateSubgoal: {kind: approach}
                                    - RecoverySubgoal
                  - PlanAction
                  - FaceCandidateAtDock: {r_hold: $r_stop}   # VERIFY at a viewpoint: hold, face the candidate
                  - StopOnSuccess
                  - subtree:
                      ref: guards
                      params: {k_s: $k_s, eps_d: $eps_d, delta_move: $delta_move, b_r: $b_r,
                               b_spin: $b_spin, margin: $margin, tau_strong: $tau_strong,
                               r_stop: $r_stop}
      - EmitAction
