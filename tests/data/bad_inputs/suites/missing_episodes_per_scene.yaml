version: 1
name: bad
scenes:
  generator: apartment
  seeds: [1]
  params: {n_rooms: 2}
protocol: {max_steps: 20}
