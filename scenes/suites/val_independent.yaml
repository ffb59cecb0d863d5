# val with the first release's perception: the independent per-frame noise model (labels,
# false positives and ITM drawn afresh every frame), pinned here since the default became
# the view-consistent model (docs/stack.md, Perception). Same 100 episodes as val; it shows
# how much of a tree's gain the old noise shape produced (docs/results.md, second table).
version: 1
name: val_independent
description: val under the independent noise model of the first release
seed: 0
scenes:
  generator: apartment
  seeds: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113,
          114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125]
  params: {}
episodes_per_scene: 4
targets: [chair, bed, plant, toilet, tv_monitor, sofa]
perception: {correlation: 0, itm_instance_noise: 0, fp_anchors_per_room: 0, itm_noise: 0.07, false_positive_rate: 0.05}
protocol: {max_steps: 500, success_distance: 0.2}
