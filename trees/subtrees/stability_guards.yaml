# Stability-Aware Action Control (paper Sec. 3.5): the four guards, run after PlanAction
# (and StopOnSuccess) IN THIS ORDER, each possibly rewriting /plan/proposed_action or
# forcing the executive state.
#
# Why this order:
#   1. StallDetector   first, so it judges progress before anything rewrites the step; a
#                      stall it finds can become VERIFY or FAILOVER at once, or a recovery
#                      request that ...
#   2. BoundedRecovery ... starts and drives in the same step.
#   3. VerifiedStop    after every guard that may change the action, so no STOP outside
#                      SUCCESS survives (AntiSpin never proposes STOP).
#   4. AntiSpin        last, so that EVERY pure turn - the planner's, a recovery's, and a
#                      heading-reset turn VerifiedStop substitutes for a STOP - counts
#                      against the spin budget B_spin. (Except the turns that face the
#                      candidate at a VERIFY viewpoint, /plan/subgoal_kind "face": looking
#                      at it is not spinning, and VERIFY's looks x views bound them.)
# Reordering changes behaviour without code: with AntiSpin first (the paper's listing
# order, trees/variants/consistnav_antispin_first.yaml) the turns the later guards substitute
# are not bounded - a planner that keeps proposing STOP makes the agent spin in place
# indefinitely, turning more than B_spin times in a row. With VerifiedStop before
# BoundedRecovery nothing changes (recovery never proposes STOP); with StallDetector after
# BoundedRecovery a recovery starts one step later.
version: 1
name: stability_guards
description: SAAC's four guards (stall, bounded recovery, verified stop, anti-spin), in order.
params:
  k_s: 12               # K_s: steps without progress that make a stall
  eps_d: 0.1            # eps_d: d_best improvement that counts as progress (m)
  delta_move: 0.1       # delta_move: translation below this is no movement (m)
  close_radius: 1.2     # a stall this close in APPROACH means VERIFY (= r_v + r_extra)
  tau_strong: 0.5       # a strong candidate earns a recovery on stall
  max_recoveries: 2     # recoveries per candidate before a stall means FAILOVER
  r_stop: 0.28          # at the docking point standing still is no stall
  b_r: 12               # B_r: escape budget (steps)
  escape_radius: 1.0    # escape subgoal distance (m)
  b_spin: 6             # B_spin: pure turns in a row (6 x 30 deg = half a turn)
  margin: 0.5           # minimum translation margin of the resampled subgoal (m)
root:
  sequence:
    name: stability_guards
    children:
      - StallDetector: {k_s: $k_s, eps_d: $eps_d, delta_move: $delta_move, close_radius: $close_radius,
                        tau_strong: $tau_strong, max_recoveries: $max_recoveries, r_stop: $r_stop}
      - BoundedRecovery: {b_r: $b_r, escape_radius: $escape_radius, eps_d: $eps_d}
      - VerifiedStop
      - AntiSpin: {b_spin: $b_spin, delta_move: $delta_move, margin: $margin}
