version: 1
name: bad
scenes:
  files: [../specs/unknown_category.yaml]
episodes_per_scene: 1
