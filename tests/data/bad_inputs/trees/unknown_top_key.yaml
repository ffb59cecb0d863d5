version: 1
name: bad
paramz: {k: 1}
root: Success
