# The Finite-State Executive Controller (paper Sec. 3.4): the seven states as state:
# branches of one selector, each with its guarded edges (transition: nodes behind condition
# leaves) and then the subgoal of its intent, written to /plan/subgoal for PlanAction.
#
#   SEARCH -> SUSPECT -> APPROACH -> VERIFY -> FINAL_APPROACH -> SUCCESS      eq. (fse_transition)
#   Q_commit -> FAILOVER -> Q_return                                          eq. (failure_route)
#
# VERIFY looks from several sides: at the docking point, then (while the gate has not
# passed, and the candidate's ITM history is at least tau_itm) at up to views - 1 more
# viewpoints round the candidate, `looks` steps each, each view within verify_budget steps;
# only a candidate confirmed from no side is failed. Each view has its own verification
# window, and the gate's dominance term is that window's (dominance: view): target frames
# outnumber look-alike frames from this side. A committed candidate that left the viable set
# is given up at once only when its ITM history is against it too (ItmHistoryBelow); on counts
# alone, VERIFY looks from its other sides first (a detector whose errors persist per view
# turns the counts against a true target as soon as it is seen from a side it is mislabelled from).
#
# SEARCH commits (to SUSPECT) only to a candidate whose ITM history is at least commit_itm,
# and its first edge is the last resort (not in the paper): with just the steps left to get
# there, back to the best hypothesis the agent has been beside, FINAL_APPROACH, and STOP.
# Its third edge (not in the paper either) acts once no frontier is left: it commits to the
# best candidate even if its look-alike frames outnumber its target frames (the m+ > m- term
# of eq. viable_candidates left out), with m_obs target frames and ITM support; VERIFY judges it.
#
# Inside a branch the edges are tried in order and the first that holds fires; "Success"
# closes each edge list so that the branch goes on to its subgoal when no edge fires.
# Invalidation comes first in every committed state: a candidate that left the viable set
# (eq. viable_candidates) is given up before anything else is considered.
# FAILOVER's branch is not here but next to this subtree in the including tree (see
# trees/consistnav.yaml), so that a variant can swap its routes (subtrees/failover.yaml)
# without copying this file. Needs UpdateCandidateMemory and TrackActiveCandidate earlier
# in the step.
version: 1
name: executive
description: FSEC - the guarded commitment chain's six states and their edges into FAILOVER.
params:
  tau_strong: 0.5       # SEARCH -> SUSPECT: a top candidate with c_hat >= this is strong
  m_persist: 2          # ... or seen in >= this many frames is persistent
  k_rank: 4             # SUSPECT -> APPROACH: steps at the top of the ranking (stable rank)
  suspect_budget: 30    # SUSPECT -> FAILOVER after this many steps without either
  r_v: 0.8              # eq. (approach_to_verify): r_v (paper value), m
  r_extra: 0.4          # eq. (approach_to_verify): r_extra, m
  n_verify: 40          # eq. (approach_to_verify): N_verify, steps
  patience: 20          # APPROACH -> VERIFY when d_best stalls this many steps
  approach_budget: 150  # APPROACH -> FAILOVER after this many steps
  r_stop: 0.28          # eq. (verified_gate): r_stop (paper value), m; also the docking radius
  tau_conf: 0.30        # eq. (verified_gate): tau_conf (paper value)
  m_obs: 3              # eq. (verified_gate): M_obs
  tau_itm: 0.12         # eq. (verified_gate): tau_itm (paper value)
  verify_budget: 30     # steps one verification view may take (reach the viewpoint, look)
  views: 3              # VERIFY looks from up to this many viewpoints, the docking point first
  looks: 8              # steps held at a viewpoint facing the candidate before the next view
  blank_looks: 2        # ... or this many looks in a row with (almost) no valid depth: a wall
                        #   between the viewpoint and the candidate, the view ends at once (0: off)
  view_change_deg: 90   # each new viewpoint at least this far round the candidate (deg)
  view_r_min: 0.9       # viewpoints 0.9-1.3 m from the candidate's centre (widened if none is
  view_r_max: 1.3       #   free): beside a chair the depth camera (>= 0.5 m) does not see it
  view_max_path: 3.0    # ... and no farther than 3 m by the planner: farther is behind a wall
  revisit_after: 100    # SEARCH without frontiers revisits candidates not seen close for this long
  lambda_r: 0.3         # SEARCH: frontier score penalty near a failed region F_t (10 m of detour) ...
  reject_radius: 2.0    # ... within this distance of it (m)
  final_budget: 20      # FINAL_APPROACH -> FAILOVER after this many steps
  dominance: view       # the gate's m+ > m- over the current view's window (episode: the paper's counts; each view keeps its own window either way)
  commit_itm: 0.12      # SEARCH -> SUSPECT only for a candidate whose ITM history is at least this (the gate's tau_itm; 0: any)
  last_resort_turns: 1.5   # the last resort: back to the best hypothesis when the budget has
  last_resort_margin: 20   #   margin + turns * d / 0.25 steps left (d: planner m to its docking point)
root:
  selector:
    name: executive
    children:
      - state:
          is: SEARCH
          children:
            - selector:
                name: search_edges
                children:
                  - sequence:            # not in the paper: the budget is nearly out, go back and stop
                      name: last_resort
                      children:
                        - LastResortDue: {m_obs: $m_obs, tau_itm: $tau_itm, turn_factor: $last_resort_turns,
                                          margin: $last_resort_margin}
                        - SelectLastResort: {m_obs: $m_obs, tau_itm: $tau_itm}
                        - transition: {to: FINAL_APPROACH, reason: last_resort}
                  - sequence:
                      name: strong_or_persistent_top
                      children:
                        - TopCandidateStrongOrPersistent: {tau_strong: $tau_strong, m_persist: $m_persist,
                                                           tau_itm: $commit_itm}
                        - SelectTopCandidate: {tau_itm: $commit_itm}
                        - transition: {to: SUSPECT, reason: strong_or_persistent}
                  - sequence:            # not in the paper: nothing left to explore, so the best
                      name: search_exhausted   # hypothesis mislabelled from most sides gets a look
                      children:
                        - FrontiersExhausted
                        - TopCandidateStrongOrPersistent: {tau_strong: $tau_strong, m_persist: $m_obs,
                                                           tau_itm: $commit_itm, dominance: false}
                        - SelectTopCandidate: {tau_itm: $commit_itm, dominance: false}
                        - transition: {to: SUSPECT, reason: search_exhausted}
                  - Success
            - selector:
                name: search_subgoal
                children:
                  - SearchFrontierSubgoal: {lambda_r: $lambda_r, reject_radius: $reject_radius}   # somewhere new after a rejection
                  - RevisitSubgoal: {after: $revisit_after}   # no frontier left: back to where the target was seen
                  - RecoverySubgoal        # nothing to revisit: wander away from failed regions
      - state:
          is: SUSPECT
          children:
            - selector:
                name: suspect_edges
                children:
                  - sequence: [CandidateInvalidated, {ItmHistoryBelow: {tau_itm: $tau_itm}},
                               {transition: {to: FAILOVER, reason: invalidated}}]
                  - sequence: [ActiveReconfirmed, {transition: {to: APPROACH, reason: reconfirmed}}]
                  - sequence: [{ActiveStableRank: {k_rank: $k_rank}}, {transition: {to: APPROACH, reason: stable_rank}}]
                  - sequence: [{StateTimeout: {steps: $suspect_budget}}, {transition: {to: FAILOVER, reason: suspect_timeout}}]
                  - Success
            - CandidateSubgoal: {kind: approach}
      - state:
          is: APPROACH
          children:
            - selector:
                name: approach_edges
                children:
                  - sequence: [CandidateInvalidated, {ItmHistoryBelow: {tau_itm: $tau_itm}},
                               {transition: {to: FAILOVER, reason: invalidated}}]
                  - sequence:
                      name: verify_radius
                      children:
                        - ApproachToVerify: {r_v: $r_v, r_extra: $r_extra, n_verify: $n_verify}
                        - BeginVerification
                        - transition: {to: VERIFY, reason: verify_radius}
                  - sequence:
                      name: progress_saturated
                      children:
                        - ApproachProgressSaturated: {patience: $patience}
                        - BeginVerification
                        - transition: {to: VERIFY, reason: progress_saturated}
                  - sequence:
                      name: approach_timeout
                      children:
                        - StateTimeout: {steps: $approach_budget}
                        - MarkActiveFailed
                        - transition: {to: FAILOVER, reason: approach_timeout}
                  - Success
            - CandidateSubgoal: {kind: approach}
      - state:
          is: VERIFY
          children:
            - selector:
                name: verify_edges
                children:
                  - sequence:
                      name: verified
                      children:
                        - VerifiedGate: {r_stop: $r_stop, tau_conf: $tau_conf, m_obs: $m_obs, tau_itm: $tau_itm,
                                         dominance: $dominance}
                        - RecordVerified
                        - DockWhereVerified    # confirmed from a later view: dock on that side
                        - transition: {to: FINAL_APPROACH, reason: verified}
                  - sequence:
                      name: refuted
                      children:
                        - CandidateInvalidated
                        - ItmHistoryBelow: {tau_itm: $tau_itm}   # counts alone: look from another side first
                        - MarkActiveFailed
                        - transition: {to: FAILOVER, reason: refuted}
                  - sequence:            # not confirmed from this side: look from another
                      name: next_view
                      children:
                        - selector:      # this view is over: looked long enough, or blocked
                            name: view_over
                            children:
                              - VerifyViewDone: {looks: $looks, budget: $verify_budget}
                              - ViewBlocked: {blank_looks: $blank_looks}
                        - NextVerifyView: {views: $views, view_change_deg: $view_change_deg,
                                           view_r_min: $view_r_min, view_r_max: $view_r_max,
                                           r_stop: $r_stop, tau_itm: $tau_itm,
                                           max_path: $view_max_path, fresh_window: true}
                  - sequence:            # not confirmed from any side: the candidate failed
                      name: verify_timeout
                      children:
                        - selector:
                            name: last_view_over
                            children:
                              - VerifyViewDone: {looks: $looks, budget: $verify_budget}
                              - ViewBlocked: {blank_looks: $blank_looks}
                        - MarkActiveFailed
                        - transition: {to: FAILOVER, reason: verify_timeout}
                  - Success
            - CandidateSubgoal: {kind: verify}   # the docking point, then the next viewpoint
      - state:
          is: FINAL_APPROACH
          children:
            - selector:
                name: final_approach_edges
                children:
                  - sequence: [{Docked: {r_dock: $r_stop}}, {transition: {to: SUCCESS, reason: docked}}]
                  - sequence: [CandidateInvalidated, {ItmHistoryBelow: {tau_itm: $tau_itm}}, MarkActiveFailed,
                               {transition: {to: FAILOVER, reason: refuted}}]
                  - LastResortActive     # the way back from the last resort: no dock timeout
                  - sequence: [{StateTimeout: {steps: $final_budget}}, {transition: {to: FAILOVER, reason: dock_timeout}}]
                  - Success
            - CandidateSubgoal: {kind: dock}
      - state:
          is: SUCCESS
          children: [HoldPosition]
