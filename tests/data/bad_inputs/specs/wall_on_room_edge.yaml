version: 1
name: two
rooms:
  - {name: a, type: living_room, rect: [0, 0, 4, 3]}
  - {name: b, type: bedroom, rect: [4, 0, 7, 3]}
walls:
  - [0, 3, 2, 3]
doors:
  - {at: [4, 1.5], width: 0.9}
objects:
  - {category: sofa, center: [2, 2.5], yaw: -90}
  - {category: bed, center: [5.9, 1.5], size: [1.4, 2.0, 1.0], yaw: 180}
