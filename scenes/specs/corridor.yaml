# corridor: a 1.2 m wide hallway with two rooms off it, drawn with extra wall segments
# rather than rooms, to show the 'walls:' form. The toilet is at the far end, behind two
# doors: a long geodesic for a short Euclidean distance.
version: 1
name: corridor
bounds: [-0.05, -0.05, 8.05, 4.05]
walls:
  - [0, 0, 8, 0]
  - [0, 4, 8, 4]
  - [0, 0, 0, 4]
  - [8, 0, 8, 4]
  - [0, 1.2, 8, 1.2]
  - [4, 1.2, 4, 4]
doors:
  - {at: [1.0, 1.2], width: 0.9}
  - {at: [7.0, 1.2], width: 0.9}
objects:
  - {category: toilet, center: [3.6, 3.6], size: [0.42, 0.68, 0.78], yaw: -90}
  - {category: plant, center: [0.35, 3.65], size: [0.5, 0.5, 1.0]}
  - {category: chair, center: [7.0, 3.7], size: [0.5, 0.5, 0.9], yaw: -90}
  - {category: table, center: [6.0, 2.6], size: [1.2, 0.8, 0.75], yaw: 0}
  - {category: decor_plant, center: [7.8, 0.2], size: [0.3, 0.3, 0.9]}
start: [0.5, 0.6, 0]
