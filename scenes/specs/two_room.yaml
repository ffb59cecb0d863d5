# two_room: a living room and a bedroom joined by one door; every target but the toilet,
# and look-alikes on both sides of the door (armchair and bench near the sofa and the bed,
# a picture beside the TV, a decorative plant beside the plant).
version: 1
name: two_room
rooms:
  - {name: living, type: living_room, rect: [0, 0, 5, 4]}
  - {name: bedroom, type: bedroom, rect: [5, 0, 8.5, 4]}
doors:
  - {at: [5, 2.0], width: 0.9}
objects:
  - {category: sofa, center: [2.0, 3.49], size: [2.0, 0.9, 0.85], yaw: -90, color: [0.3, 0.35, 0.5]}
  - {category: tv_monitor, center: [2.0, 0.26], size: [1.3, 0.4, 1.25], yaw: 90}
  - {category: picture, center: [3.6, 0.08], size: [0.7, 0.04, 0.5], yaw: 90}
  - {category: armchair, center: [0.5, 1.8], size: [0.85, 0.85, 0.85], yaw: 0, color: [0.35, 0.35, 0.55]}
  - {category: plant, center: [4.65, 3.65], size: [0.5, 0.5, 1.2]}
  - {category: decor_plant, center: [0.25, 0.25], size: [0.3, 0.3, 0.9]}
  - {category: bed, center: [7.7, 2.6], size: [1.5, 1.5, 1.0], yaw: 180}
  - {category: bench, center: [6.55, 2.6], size: [1.3, 0.45, 0.48], yaw: 180, color: [0.35, 0.45, 0.65]}
  - {category: chair, center: [8.15, 0.3], size: [0.5, 0.5, 0.9], yaw: 180}
  - {category: cabinet, center: [5.6, 3.7], size: [0.9, 0.45, 1.6], yaw: -90}
start: [1.0, 1.0, 0]
