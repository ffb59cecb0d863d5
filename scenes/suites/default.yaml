# What `make demo` runs, twice (consistnav and the non-executive baseline): small enough to
# finish in under 10 minutes on 2 cores, on scenes disjoint from val.yaml's.
version: 1
name: default
description: demo suite, 8 apartments x 2 episodes, Habitat protocol
seed: 0
scenes:
  generator: apartment
  seeds: [201, 202, 203, 204, 205, 206, 207, 208]
  params: {}
episodes_per_scene: 2
protocol: {max_steps: 500, success_distance: 0.2}
