version: 1
name: bad
subtrees: {g: notes.txt}
root:
  sequence:
    - subtree: g
    - Success
