version: 1
name: bad
subtrees: {g: no_such_subtree.yaml}
root:
  sequence:
    - subtree: g
    - Success
