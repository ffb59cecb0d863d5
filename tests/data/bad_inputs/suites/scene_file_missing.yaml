version: 1
name: bad
scenes:
  files: [no_such_spec.yaml]
episodes_per_scene: 1
