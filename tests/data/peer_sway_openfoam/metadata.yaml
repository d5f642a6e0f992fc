# peer_sway (config/peer_sway.yaml) with OpenFOAM, for issue 14/15 (see README.md beside this file).
solver: interFoam
openfoam: "v1912 (Debian openfoam 1912.200626-1+b1)"
writer: "python3 scripts/openfoam_case.py write --case peer_sway --dx DX --duration 10; blockMesh; interFoam; python3 scripts/openfoam_case.py reduce"
motion: {sway_m: 0.01, omega: 4.0, ramp_time: 0.0, start: "fluid at rest relative to the tank (initial U = 0.04 m/s with the tank)"}
water_depth: 0.3
probe_x: {left: 0.02, right: 1.06}
elevation: "tank frame, m above the tank bottom, where alpha.water crosses 0.5"
sample_rate_hz: 50
dt_control: {adjustTimeStep: true, maxCo: 0.5, maxAlphaCo: 0.5, maxDeltaT: 0.005}
half_peak_to_peak_mm:
  dx0.01: {"0-3.1416": {left: 41.2, right: 38.5}, "0-10": {left: 70.0, right: 69.5}}
  dx0.02: {"0-3.1416": {left: 42.3, right: 38.5}, "0-10": {left: 68.9, right: 68.3}}
linear_theory_left_wall_first_two_periods:   # Faltinsen modal solution, co-moving start, odd modes to n = 59
  linear_max_abs_mm: 44.7
  dx0.01: {rms_diff_mm: 2.2, max_diff_mm: 7.2}
  dx0.02: {rms_diff_mm: 2.3, max_diff_mm: 7.2}
cpu_s:   # user+sys, serial, 2-core shared machine (load average ~2-3)
  dx0.01: {cells: 6480, steps: 2007, simulated_s: 10, cpu_s: 70.9, cpu_s_per_sim_s: 7.09}
  dx0.02: {cells: 1620, steps: 2007, simulated_s: 10, cpu_s: 19.5, cpu_s_per_sim_s: 1.95}
