# The comparison case measured with peer codes: tank 1.08 x 0.6 m, one water layer 0.3 m
# deep, sway 1 cm at 4.0 rad/s, 10 s.
slosh_node:
  ros__parameters:
    tank: {length: 1.08, height: 0.6, breadth: 1.0}
    layers:
      names: [water]
      density: [1000.0]
      viscosity: [1.0e-3]
      thickness: [0.3]
      surface_tension: [0.0727]
    motion:
      sway: {amplitude: 0.01, frequency: 4.0}
    # Courant-limited step (courant 0.2), at most 0.004 s; no CCSF (capillary length 2.7 mm < dx).
    # Against the fixed 0.002 s with the CCSF, the rms difference from linear sway theory over the
    # first two periods moved 5.3 -> 5.3 % at dx 0.01 and 7.0 -> 5.6 % at 0.02 (README "Cases")
    solver: {dx: 0.01, dt_mode: cfl, courant: 0.2, dt: 0.004, tension: false}
    probes: {names: [left, centre], x: [0.02, 0.54]}
    run: {duration: 10.0, output_rate: 50.0}
