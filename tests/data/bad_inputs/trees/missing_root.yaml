version: 1
name: bad
