version: 1
name: bad
root:
  inverter: [Success, Failure]
