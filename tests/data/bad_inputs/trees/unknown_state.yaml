version: 1
name: bad
root:
  selector:
    - state: {is: SERACH, children: [Success]}
