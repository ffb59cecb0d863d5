version: 1
name: bad
root:
  sequence:
    - subtree: gaurds
    - Success
