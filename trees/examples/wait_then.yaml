# A reusable subtree: stay RUNNING for `ticks` ticks, then enter the state `next`.
# Included by state_machine.yaml with its own params; it is a valid tree on its own too:
#   consistnav-bt validate trees/examples/wait_then.yaml --set ticks=5
version: 1
name: wait_then
description: RUNNING for `ticks` ticks, then a transition to `next`.
params:
  ticks: 2
  next: SEARCH
root:
  sequence:
    name: wait_then
    children:
      - TickCounter: {duration: $ticks, completion_status: SUCCESS}
      - transition: {to: $next, reason: waited}
