# Molin et al. (2012) three-layer tank at rest (the default case). Layer thicknesses are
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
    # Courant-limited step (courant 0.2), at most 0.008 s: 3.5 times the speed of a fixed 0.002 s,
    # and less numerical damping of the resonance. No CCSF tension (the layers' sigma stays for the
    # linear model): the capillary lengths (0.6-5.8 mm) are below dx, it moved row k's interfaces by
    # under 2 %, and it costs a third of a step (README "Cases")
    solver: {dx: 0.02, dt_mode: cfl, courant: 0.2, dt: 0.008, tension: false}
    probes: {names: [left], x: [0.02]}
    run: {duration: 10.0, output_rate: 50.0}
