# Development suite: 25 generated apartments x 4 episodes = 100 episodes, all six target
# categories, the full Habitat protocol (500 steps, 0.2 m success distance). The ablation
# table in docs/results.md is computed on this suite.
version: 1
name: val
description: development suite, 25 apartments x 4 episodes, Habitat protocol
seed: 0
scenes:
  generator: apartment
  seeds: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113,
          114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125]
  params: {}
episodes_per_scene: 4
targets: [chair, bed, plant, toilet, tv_monitor, sofa]
perception: {}
protocol: {max_steps: 500, success_distance: 0.2}
