# SEALED test suite: 75 generated apartments x 4 episodes = 300 episodes, on seeds 1001-1075,
# which no other suite, test or benchmark uses (smoke 1-2, val 101-125, default 201-208,
# large 2001-2034, train 5001-5060; tests and benchmarks generate apartments on seeds below
# 100, 5001 and 9001). Same generator defaults, targets and Habitat protocol as val.yaml.
#
# Run it ONCE, at the end, at ONE commit, with every tree of the table:
#     consistnav-bt ablate --suite test --out runs/test --workers 2 --resume
# (`--resume` continues across sittings; a resume at another commit is refused with
# error[mixed-commits]). Never tune, calibrate or debug on it: develop on `val`. A number
# measured here after a change made because of an earlier number measured here is a
# number on a used set, and docs/results.md must say so (docs/trials.md, "Suites").
version: 1
name: test
description: sealed test suite, 75 apartments x 4 episodes (seeds 1001-1075), run once at the end
seed: 0
scenes:
  generator: apartment
  seeds: [1001, 1002, 1003, 1004, 1005, 1006, 1007, 1008, 1009, 1010,
          1011, 1012, 1013, 1014, 1015, 1016, 1017, 1018, 1019, 1020,
          1021, 1022, 1023, 1024, 1025, 1026, 1027, 1028, 1029, 1030,
          1031, 1032, 1033, 1034, 1035, 1036, 1037, 1038, 1039, 1040,
          1041, 1042, 1043, 1044, 1045, 1046, 1047, 1048, 1049, 1050,
          1051, 1052, 1053, 1054, 1055, 1056, 1057, 1058, 1059, 1060,
          1061, 1062, 1063, 1064, 1065, 1066, 1067, 1068, 1069, 1070,
          1071, 1072, 1073, 1074, 1075]
  params: {}
episodes_per_scene: 4
targets: [chair, bed, plant, toilet, tv_monitor, sofa]
perception: {}
protocol: {max_steps: 500, success_distance: 0.2}
