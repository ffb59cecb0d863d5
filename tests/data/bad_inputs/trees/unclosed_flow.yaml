version: 1
name: bad
root: {sequence: [Success
