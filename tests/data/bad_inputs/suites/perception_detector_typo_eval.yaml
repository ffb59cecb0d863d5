version: 1
name: bad
scenes:
  generator: apartment
  seeds: [1]
  params: {n_rooms: 2}
episodes_per_scene: 1
protocol: {max_steps: 20}
perception: {detector: learnd}
