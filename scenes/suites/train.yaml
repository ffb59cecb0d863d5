# Training apartments of the learned detector (docs/perception.md): 60 generated apartments
# on seeds 5001-5060, far from every other suite's (smoke 1-2, val 101-125, default 201-208;
# the evidence issue's test and large suites are to take seeds below 5000). The detector and
# verifier never see any other suite's apartments, so `perception eval --suite val` measures
# them on unseen homes. `perception dataset` renders frames here; this suite is not for trials.
version: 1
name: train
description: learned-perception training apartments, 60 scenes (seeds 5001-5060)
seed: 0
scenes:
  generator: apartment
  seeds: [5001, 5002, 5003, 5004, 5005, 5006, 5007, 5008, 5009, 5010,
          5011, 5012, 5013, 5014, 5015, 5016, 5017, 5018, 5019, 5020,
          5021, 5022, 5023, 5024, 5025, 5026, 5027, 5028, 5029, 5030,
          5031, 5032, 5033, 5034, 5035, 5036, 5037, 5038, 5039, 5040,
          5041, 5042, 5043, 5044, 5045, 5046, 5047, 5048, 5049, 5050,
          5051, 5052, 5053, 5054, 5055, 5056, 5057, 5058, 5059, 5060]
  params: {}
episodes_per_scene: 2
protocol: {max_steps: 500, success_distance: 0.2}
