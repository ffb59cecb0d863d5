# CI-sized: two small apartments, one episode each, a short budget. Checks that the whole
# pipeline (plan, world, stack, tree, record, causes, summary) runs; its SR means nothing.
version: 1
name: smoke
description: CI smoke trial, 2 scenes x 1 episode, 120-step budget
seed: 0
scenes:
  generator: apartment
  seeds: [1, 2]
  params: {}
episodes_per_scene: 1
protocol: {max_steps: 120}
