# studio: one 5 x 4 m room with one object of each target category and two look-alikes.
# The smallest scene; the tests and the quick-start examples use it.
version: 1
name: studio
wall_height: 2.5
wall_thickness: 0.1
rooms:
  - {name: main, type: living_room, rect: [0, 0, 5, 4]}
objects:
  - {category: sofa, center: [1.4, 3.45], size: [1.9, 0.9, 0.85], yaw: -90, color: [0.45, 0.25, 0.2]}
  - {category: tv_monitor, center: [1.4, 0.3], size: [1.2, 0.4, 1.2], yaw: 90}
  - {category: bed, center: [3.9, 2.9], size: [1.5, 2.0, 1.0], yaw: 180, color: [0.35, 0.45, 0.65]}
  - {category: table, center: [3.6, 0.9], size: [1.0, 0.7, 0.75], yaw: 90}
  - {category: chair, center: [3.6, 0.31], size: [0.48, 0.5, 0.9], yaw: 90}
  - {category: plant, center: [0.35, 0.35], size: [0.5, 0.5, 1.1]}
  - {category: toilet, center: [4.6, 0.45], size: [0.42, 0.68, 0.78], yaw: 180}
  - {category: armchair, center: [0.5, 2.0], size: [0.85, 0.85, 0.85], yaw: 0, color: [0.5, 0.3, 0.22]}
  - {category: picture, center: [2.5, 3.93], size: [0.8, 0.04, 0.6], yaw: -90}
start: [2.5, 2.0, 0]
