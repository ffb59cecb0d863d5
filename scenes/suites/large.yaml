# SEALED large-home suite: 34 generated apartments x 3 episodes = 102 episodes, 7 rooms and
# 11-14 m a side (the generator's defaults are 4 rooms, 6-9 m), on seeds 2001-2034, which no
# other suite, test or benchmark uses (see test.yaml). Targets and protocol as val.yaml: the
# same 500-step budget in homes of about 2.8 times the floor area, so searches are long
# and the budget is tight.
#
# Like test.yaml, run it ONCE, at the end, at ONE commit, never for tuning:
#     consistnav-bt ablate --suite large --out runs/large --workers 2 --resume
version: 1
name: large
description: sealed large-home suite, 34 apartments x 3 episodes, 7 rooms, 11-14 m (seeds 2001-2034)
seed: 0
scenes:
  generator: apartment
  seeds: [2001, 2002, 2003, 2004, 2005, 2006, 2007, 2008, 2009, 2010,
          2011, 2012, 2013, 2014, 2015, 2016, 2017, 2018, 2019, 2020,
          2021, 2022, 2023, 2024, 2025, 2026, 2027, 2028, 2029, 2030,
          2031, 2032, 2033, 2034]
  params: {n_rooms: 7, size_range: [11.0, 14.0]}
episodes_per_scene: 3
targets: [chair, bed, plant, toilet, tv_monitor, sofa]
perception: {}
protocol: {max_steps: 500, success_distance: 0.2}
