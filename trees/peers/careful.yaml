# A stronger PEER of the executive: the non-executive baseline (trees/ablation/non_executive.yaml)
# plus what a careful engineer adds on their own, without the ConsistNav paper.
#
# Same structure and stack as the baseline (no state machine, no candidate memory, no guards,
# no failover routes); three of its leaves are replaced by careful ones (behaviours/careful.py,
# consistnav_bt/algo/careful.py, docs/behaviours.md#the-careful-peer):
#   - UpdateCarefulTracks: detections fused over frames into tracks whose confidence decays
#     every frame (faster when the track is in view and not detected), is boosted by target
#     detections weighted by ITM and cut by labels of the target's look-alike group;
#   - CarefulGoalSubgoal: head for the most confident track (kept while confident: no dithering);
#   - CarefulArrival: at the approach point, look at the goal; STOP only after n_frames target
#     frames (the target label in the majority), mean ITM >= itm_threshold and a re-detection
#     on arrival (within arrive_radius of the approach point, or at it); after look_steps
#     frames there without, reject the track and explore again.
#
# Its few thresholds are the params below (override with --set NAME=VALUE). Frozen on
# 2026-12-22 after a sweep on val's first 40 episodes (docs/results.md, "The careful peer's
# thresholds"): none of n_frames 3 / 6, itm_threshold 0.15 / 0.25, look_steps 12 beat them.
#   consistnav-bt validate trees/peers/careful.yaml
#   consistnav-bt trial --tree trees/peers/careful.yaml --suite smoke --out runs/careful-smoke
version: 1
name: careful
description: Careful peer - decaying fused tracks, N-frame + ITM stop rule, re-detection on arrival.
params:
  radius: 0.75          # association radius (m), the baseline's merge_radius and the executive's r_m
  decay: 0.99           # confidence x this per frame (half-life ~70 frames unseen)
  miss_decay: 0.85      # ... and x this on a frame the track is in view (<= 2.5 m, not occluded) and not detected
  itm_threshold: 0.2    # mean ITM to stop; also the ITM of a full-weight boost (between look-alike and other ITM)
  tau_conf: 0.5         # a track this confident and seen in min_frames frames is a goal (the baseline's values)
  min_frames: 2
  n_frames: 4           # stop only after the goal was labelled the target in >= 4 frames (and in the majority)
  arrive_radius: 0.5    # arrival starts this close to the approach point (m): target frames from then on re-detect
  look_steps: 8         # look frames at the goal for a re-detection before it is rejected
  r_stop: 0.28          # at the goal within this planner distance of the approach point (m), the baseline's
  scan_turns: 12
subtrees:
  initial_scan: ../subtrees/initial_scan.yaml
root:
  sequence:
    name: step
    children:
      - Perceive
      - UpdateMaps
      - UpdateCarefulTracks: {radius: $radius, decay: $decay, miss_decay: $miss_decay,
                              itm_threshold: $itm_threshold}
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
                        - CarefulGoalSubgoal: {tau_conf: $tau_conf, min_frames: $min_frames}
                        - FrontierSubgoal
                        - RecoverySubgoal      # no frontier left: wander
                  - PlanAction
                  - CarefulArrival: {r_stop: $r_stop, arrive_radius: $arrive_radius, look_steps: $look_steps,
                                     n_frames: $n_frames, itm_threshold: $itm_threshold}
      - EmitAction
