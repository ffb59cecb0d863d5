# The smallest useful tree: what a tree file looks like, for a first `validate` and `show`.
# Uses only py_trees' standard leaves, so it runs with no simulator:
#   consistnav-bt validate trees/examples/hello.yaml
#   consistnav-bt show trees/examples/hello.yaml
version: 1
name: hello
description: A sequence that writes a key, checks it, and succeeds.
params:
  greeting: hello
root:
  sequence:
    name: hello
    children:
      - SetBlackboardVariable: {variable_name: /episode/id, variable_value: $greeting}
      - CheckBlackboardVariableValue: {variable_name: /episode/id, operator: "==", value: $greeting}
      - Success
