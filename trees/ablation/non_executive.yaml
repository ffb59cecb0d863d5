# Ablation row 1 of the paper's Table 2: the NON-EXECUTIVE baseline, VLFM/ApexNav-style.
#
# An honest, strong detect-then-go loop on the same stack as every other tree: target
# detections are fused into objects (score-weighted position, max-score confidence, frame
# count); once the most confident object is confident (max score >= tau_conf) and was seen
# in at least two frames, the agent heads for a navigable point beside it and STOPs within
# r_stop of that point; otherwise it explores frontiers (after the 12-turn initial scan).
# No candidate memory, no state machine (no state: branches, hence no state graph), no
# verification and no guards - which is exactly what the other rows add.
version: 1
name: non_executive
description: Non-executive baseline - fused detections, go to the best confident target, stop near it.
params:
  merge_radius: 0.75    # same association radius as the executive's r_m
  tau_conf: 0.5         # an object whose best detection scored >= 0.5 is a goal
  min_frames: 2         # ... once seen in at least 2 frames
  r_stop: 0.28          # stop within this planner distance of the approach point (m)
  scan_turns: 12
subtrees:
  initial_scan: ../subtrees/initial_scan.yaml
root:
  sequence:
    name: step
    children:
      - Perceive
      - UpdateMaps
      - FuseTargetDetections: {merge_radius: $merge_radius}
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
                        - BaselineTargetSubgoal: {tau_conf: $tau_conf, min_frames: $min_frames}
                        - FrontierSubgoal
                        - RecoverySubgoal      # no frontier left: wander
                  - PlanAction
                  - BaselineStop: {r_stop: $r_stop}
      - EmitAction
