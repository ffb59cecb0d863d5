# SEALED third test suite: 75 generated apartments x 4 episodes = 300 episodes, on seeds
# 6001-6075, which no other suite, test or benchmark uses (smoke 1-2, val 101-125, default
# 201-208, test 1001-1075, large 2001-2034, test2 3001-3075, large2 4001-4034, train
# 5001-5060, large3 7001-7034; tests and benchmarks generate apartments on seeds below 100,
# 5001 and 9001). Same generator defaults, targets and Habitat protocol as val.yaml, test.yaml
# and test2.yaml.
#
# Why a third one: `test2` was run once (docs/results.md) and its records were then read to
# find a change (docs/executive.md, "A view facing a wall ends at once"), so it is a used
# set. The executive changes made after `b06ac97` were developed on `val` only and are
# measured here, with large3.yaml at the same commit.
#
# Run it ONCE, at ONE commit, with every tree of the table:
#     consistnav-bt ablate --suite test3 --out runs/test3 --workers 2 --resume
# (`--resume` continues across sittings; a resume with other code is refused with
# error[mixed-commits]). Never tune, calibrate or debug on it: develop on `val`.
#
# Not run yet. Its round's commit is 4d8c129, where large3.yaml was run on 2026-12-25: run
# it from a worktree at that commit (git worktree add --detach ../sealed3 4d8c129).
version: 1
name: test3
description: third sealed test suite, 75 apartments x 4 episodes (seeds 6001-6075), run once
seed: 0
scenes:
  generator: apartment
  seeds: [6001, 6002, 6003, 6004, 6005, 6006, 6007, 6008, 6009, 6010,
          6011, 6012, 6013, 6014, 6015, 6016, 6017, 6018, 6019, 6020,
          6021, 6022, 6023, 6024, 6025, 6026, 6027, 6028, 6029, 6030,
          6031, 6032, 6033, 6034, 6035, 6036, 6037, 6038, 6039, 6040,
          6041, 6042, 6043, 6044, 6045, 6046, 6047, 6048, 6049, 6050,
          6051, 6052, 6053, 6054, 6055, 6056, 6057, 6058, 6059, 6060,
          6061, 6062, 6063, 6064, 6065, 6066, 6067, 6068, 6069, 6070,
          6071, 6072, 6073, 6074, 6075]
  params: {}
episodes_per_scene: 4
targets: [chair, bed, plant, toilet, tv_monitor, sofa]
perception: {}
protocol: {max_steps: 500, success_distance: 0.2}
