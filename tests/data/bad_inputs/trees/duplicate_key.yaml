version: 1
name: bad
root:
  sequence: {name: s, name: t, children: [Success]}
