# val under the learned detector and verifier (docs/perception.md): the same 100 episodes as
# val.yaml, perception from the shipped torch weights instead of the simulated noise model.
# For the ablation under learned perception (docs/results.md):
#     consistnav-bt ablate --suite val_learned --out runs/val-learned --workers 2 --resume
version: 1
name: val_learned
description: val under the learned detector and verifier (shipped weights)
seed: 0
scenes:
  generator: apartment
  seeds: [101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 111, 112, 113,
          114, 115, 116, 117, 118, 119, 120, 121, 122, 123, 124, 125]
  params: {}
episodes_per_scene: 4
targets: [chair, bed, plant, toilet, tv_monitor, sofa]
perception: {detector: learned}
protocol: {max_steps: 500, success_distance: 0.2}
