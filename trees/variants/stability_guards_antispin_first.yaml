# VARIANT of subtrees/stability_guards.yaml with AntiSpin FIRST (the order the paper lists
# the guards in), then StallDetector, BoundedRecovery, VerifiedStop.
#
# AntiSpin now only sees the planner's own proposal: a turn that a later guard substitutes -
# the heading reset VerifiedStop puts in place of a STOP outside SUCCESS, or a recovery's
# turn - is emitted without counting against B_spin. With a planner that keeps proposing
# STOP, the agent turns in place step after step, more than B_spin times in a row; the
# shipped order (AntiSpin last) breaks that loop after B_spin turns.
#
# `extends` keeps the shipped file's params (one source of truth); only the root differs,
# and it lists the same four leaves with the same params, reordered.
version: 1
name: stability_guards_antispin_first
description: SAAC guards with AntiSpin first (a reconfiguration example).
extends: ../subtrees/stability_guards.yaml
root:
  sequence:
    name: stability_guards
    children:
      - AntiSpin: {b_spin: $b_spin, delta_move: $delta_move, margin: $margin}
      - StallDetector: {k_s: $k_s, eps_d: $eps_d, delta_move: $delta_move, close_radius: $close_radius,
                        tau_strong: $tau_strong, max_recoveries: $max_recoveries, r_stop: $r_stop}
      - BoundedRecovery: {b_r: $b_r, escape_radius: $escape_radius, eps_d: $eps_d}
      - VerifiedStop
