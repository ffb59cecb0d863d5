# The 360-degree turn-in-place scan that VLFM and ApexNav run at the start of an episode:
# 12 LEFT turns of 30 degrees, while Perceive / UpdateMaps / the candidate memory keep
# running, so the executive starts with a map and candidates all around the agent.
#
# The subtree is SUCCESS on a scan step (it proposed LEFT) and FAILURE once the scan is
# over, so it goes first in a selector whose next branch is the executive:
#
#   subtrees: {initial_scan: subtrees/initial_scan.yaml}
#   ...
#   - Perceive
#   - UpdateMaps
#   - UpdateCandidateMemory
#   - selector:
#       - subtree: initial_scan                          # or {ref: initial_scan, params: {turns: 0}}
#       - sequence: [subtree: executive, PlanAction, subtree: guards]
#   - EmitAction
version: 1
name: initial_scan
description: Turn in place for the first `turns` steps of the episode (VLFM/ApexNav initial scan).
params:
  turns: 12          # 12 x 30 degrees = one full turn
root:
  InitialScan: {turns: $turns}
