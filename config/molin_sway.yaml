# Molin et al. (2012) three-layer tank, harmonic sway 1 cm at 3.62 rad/s. Layer thicknesses are
# INFERRED from the paper's quoted natural frequencies (see README), not measured.
slosh_node:
  ros__parameters:
    tank: {length: 1.08, height: 0.9, breadth: 1.0}
    layers:
      names: [cyclohexane, water, dichloromethane]
      density: [780.0, 1000.0, 1300.0]        # kg/m^3, top to bottom
      viscosity: [1.014e-3, 1.0e-3, 3.9e-4]   # Pa s
      thickness: [0.333, 0.149, 0.157]        # m (inferred)
      surface_tension: [0.00247, 0.0727, 0.0278]  # N/m, interface on top of each layer
    solver: {dx: 0.02, dt: 0.002}
    motion:
      sway: {amplitude: 0.01, frequency: 3.62}  # m, rad/s
    probes: {names: [left], x: [0.02]}
    run: {duration: 20.0, output_rate: 50.0}
