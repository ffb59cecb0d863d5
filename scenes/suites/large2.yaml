# SEALED second large-home suite: 34 generated apartments x 3 episodes = 102 episodes, 7
# rooms and 11-14 m a side, on seeds 4001-4034, which no other suite, test or benchmark uses
# (see test2.yaml). Targets and protocol as large.yaml: the same 500-step budget in homes of
# about 2.8 times the floor area of val's.
#
# Why a second one: `large` was run once and is a used set (see test2.yaml).
#
# Like test2.yaml, run it ONCE, at ONE commit, never for tuning:
#     consistnav-bt ablate --suite large2 --out runs/large2 --workers 2 --resume
#
# Run once, at b06ac97, 2026-12-25: docs/results.md ("The sealed `large2` suite").
version: 1
name: large2
description: second sealed large-home suite, 34 apartments x 3 episodes, 7 rooms, 11-14 m (seeds 4001-4034)
seed: 0
scenes:
  generator: apartment
  seeds: [4001, 4002, 4003, 4004, 4005, 4006, 4007, 4008, 4009, 4010,
          4011, 4012, 4013, 4014, 4015, 4016, 4017, 4018, 4019, 4020,
          4021, 4022, 4023, 4024, 4025, 4026, 4027, 4028, 4029, 4030,
          4031, 4032, 4033, 4034]
  params: {n_rooms: 7, size_range: [11.0, 14.0]}
episodes_per_scene: 3
targets: [chair, bed, plant, toilet, tv_monitor, sofa]
perception: {}
protocol: {max_steps: 500, success_distance: 0.2}
