version: 1
name: two
rooms:
  - {name: a, type: living_room, rect: [0, 0, 4, 3]}
  - {name: b, type: bedroom, rect: [100000, 0, 100003, 3]}
objects:
  - {category: sofa, center: [2, 2.5], yaw: -90}
  - {category: bed, center: [100001.9, 1.5], size: [1.4, 2.0, 1.0], yaw: 180}
