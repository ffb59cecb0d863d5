# SEALED test under the learned detector and verifier (docs/perception.md): the same 300
# episodes as test.yaml (seeds 1001-1075), perception from the shipped torch weights instead
# of the simulated noise model. For issue 12's ablation under learned perception; run it ONCE,
# at ONE commit, with every tree of the table:
#     consistnav-bt ablate --suite test_learned --out runs/test-learned --workers 2 --resume
# Never tune, calibrate or debug on it: develop on `val` / `val_learned` (docs/trials.md).
version: 1
name: test_learned
description: sealed test suite under the learned detector and verifier (shipped weights), run once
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
perception: {detector: learned}
protocol: {max_steps: 500, success_distance: 0.2}
