version: 1
name: bad
root:
  parallel:
    policy: success_on_some
    children: [Success, Success]
