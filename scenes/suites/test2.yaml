# SEALED second test suite: 75 generated apartments x 4 episodes = 300 episodes, on seeds
# 3001-3075, which no other suite, test or benchmark uses (smoke 1-2, val 101-125, default
# 201-208, test 1001-1075, large 2001-2034, large2 4001-4034, train 5001-5060; tests and
# benchmarks generate apartments on seeds below 100, 5001 and 9001). Same generator
# defaults, targets and Habitat protocol as val.yaml and test.yaml.
#
# Why a second one: `test` was run once (docs/results.md) and its records were then read to
# diagnose the executive, so it is a used set. The executive changes made after it
# (docs/executive.md, "A third round") were developed on `val` only and are measured here.
#
# Run it ONCE, at ONE commit, with every tree of the table:
#     consistnav-bt ablate --suite test2 --out runs/test2 --workers 2 --resume
# (`--resume` continues across sittings; a resume with other code is refused with
# error[mixed-commits]). Never tune, calibrate or debug on it: develop on `val`.
#
# Run once, at b06ac97, 2026-12-22: docs/results.md ("Status on 2026-12-25, second round").
# Its records have since been read to find a change (docs/executive.md, "A view facing a
# wall ends at once"): it is a USED set now, like test.yaml.
version: 1
name: test2
description: second sealed test suite, 75 apartments x 4 episodes (seeds 3001-3075), run once
seed: 0
scenes:
  generator: apartment
  seeds: [3001, 3002, 3003, 3004, 3005, 3006, 3007, 3008, 3009, 3010,
          3011, 3012, 3013, 3014, 3015, 3016, 3017, 3018, 3019, 3020,
          3021, 3022, 3023, 3024, 3025, 3026, 3027, 3028, 3029, 3030,
          3031, 3032, 3033, 3034, 3035, 3036, 3037, 3038, 3039, 3040,
          3041, 3042, 3043, 3044, 3045, 3046, 3047, 3048, 3049, 3050,
          3051, 3052, 3053, 3054, 3055, 3056, 3057, 3058, 3059, 3060,
          3061, 3062, 3063, 3064, 3065, 3066, 3067, 3068, 3069, 3070,
          3071, 3072, 3073, 3074, 3075]
  params: {}
episodes_per_scene: 4
targets: [chair, bed, plant, toilet, tv_monitor, sofa]
perception: {}
protocol: {max_steps: 500, success_distance: 0.2}
