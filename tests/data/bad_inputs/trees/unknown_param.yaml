version: 1
name: bad
root:
  sequence:
    - TickCounter: {duraton: 3}
    - Success
