# VARIANT of subtrees/stability_guards.yaml with AntiSpin FIRST (the order the paper lists
# the guards in), then StallDetector, BoundedRecovery, VerifiedStop.
#
# AntiSpin now only sees the planner's own proposal: a turn that a later guard substitutes -
# the heading reset VerifiedStop puts in place of a STOP outside SUCCESS, or a recovery's
# turn - is emitted without counting against B_spin. With a planner that keeps proposing
# STOP, the agent turns in place step after step, more than B_spin times in a row; the
# shipped order (AntiSpin last) breaks that loop after B_spin turns.
version: 1
name: stability_guards_antispin_first
description: SAAC guards with AntiSpin first (a reconfiguration example).
params:
  b_spin: 6
  margin: 0.5
  delta_move: 0.1
root:
  sequence:
    name: stability_guards
    children:
      - AntiSpin: {b_spin: $b_spin, delta_move: $delta_move, margin: $margin}
      - StallDetector
      - BoundedRecovery
      - VerifiedStop
