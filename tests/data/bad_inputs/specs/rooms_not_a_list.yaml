version: 1
name: r
rooms: {name: a, rect: [0, 0, 4, 3]}
