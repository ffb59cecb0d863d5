# SEALED third large-home suite: 34 generated apartments x 3 episodes = 102 episodes, 7
# rooms and 11-14 m a side, on seeds 7001-7034, which no other suite, test or benchmark uses
# (see test3.yaml). Targets and protocol as large.yaml and large2.yaml.
#
# Why a third one: the executive changed after `large2` was run (see test3.yaml); large2's
# records were read only to report them.
#
# Like test3.yaml, run it ONCE, at ONE commit (test3's), never for tuning:
#     consistnav-bt ablate --suite large3 --out runs/large3 --workers 2 --resume
#
# Run once, at 4d8c129, 2026-12-25: docs/results.md ("Status on 2026-12-25, third round").
version: 1
name: large3
description: third sealed large-home suite, 34 apartments x 3 episodes, 7 rooms, 11-14 m (seeds 7001-7034)
seed: 0
scenes:
  generator: apartment
  seeds: [7001, 7002, 7003, 7004, 7005, 7006, 7007, 7008, 7009, 7010,
          7011, 7012, 7013, 7014, 7015, 7016, 7017, 7018, 7019, 7020,
          7021, 7022, 7023, 7024, 7025, 7026, 7027, 7028, 7029, 7030,
          7031, 7032, 7033, 7034]
  params: {n_rooms: 7, size_range: [11.0, 14.0]}
episodes_per_scene: 3
targets: [chair, bed, plant, toilet, tv_monitor, sofa]
perception: {}
protocol: {max_steps: 500, success_distance: 0.2}
