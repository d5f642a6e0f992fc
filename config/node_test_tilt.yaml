# Small, cheap case for the node's rclpy tests (tests/rclpy/test_node.py): one water layer
# 0.2 m deep in a 0.6 m x 0.4 m tank at dx = 0.02 m (300 particles), two probes.
slosh_node:
  ros__parameters:
    tank: {length: 0.6, height: 0.4, breadth: 0.5}
    layers:
      names: [water]
      density: [1000.0]
      viscosity: [1.0e-3]
      thickness: [0.2]
      surface_tension: [0.0]
    solver: {dx: 0.02, dt: 0.002}
    probes: {names: [left, right], x: [0.1, 0.5]}
    run: {output_rate: 50.0}
    input:
      source: pose_twist
      filter_cutoff: 5.0
    output: {cloud_rate: 1.0}
