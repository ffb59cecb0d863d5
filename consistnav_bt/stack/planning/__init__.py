"""Planning: the geodesic planner on the inflated occupancy grid, path -> discrete action."""
