version: 1
name: bad
root:
  sequence:
    - TickCounter: {duration: three}
    - Success
