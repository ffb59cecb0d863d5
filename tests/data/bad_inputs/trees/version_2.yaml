version: 2
name: bad
root: Success
