# Independent reference for issue 14 row k (see README.md beside this file).
solver: multiphaseInterFoam
openfoam: "v1912 (Debian openfoam 1912.200626-1+b1)"
writer: "python3 scripts/openfoam_case.py write --case molin --dx DX --duration 40; blockMesh; multiphaseInterFoam; python3 scripts/openfoam_case.py reduce"
motion: {roll_deg: 1.0, omega: 1.83, pivot_x: 0.54, pivot_z: 0.0, ramp: "smoothstep s^2(3-2s), s = t/ramp_time", ramp_time: 6.866869}
layers_bottom_up: {dcm: 0.157, water: 0.149, cyclohexane: 0.333}
probe_x: {left: 0.02, right: 1.06}
elevation: "tank frame, m above the tank bottom, where the volume-fraction sum of the phases below crosses 0.5"
sample_rate_hz: 50
dt_control: {adjustTimeStep: true, maxCo: 0.5, maxAlphaCo: 0.5, maxDeltaT: 0.005, dt_used: 0.005}
rest_elevation:   # what the CSVs read at rest (crossing of partly filled cells), m
  dx0.01: {free_surface: 0.639444, cyclohexane_water: 0.306667, water_dcm: 0.157857}
  dx0.02: {free_surface: 0.639474, cyclohexane_water: 0.304286, water_dcm: 0.158235}
half_peak_to_peak_mm:
  dx0.01:
    "0-10":  {left: {free_surface: 11.0, cyclohexane_water: 18.0, water_dcm: 11.7}, right: {free_surface: 11.0, cyclohexane_water: 17.0, water_dcm: 12.5}}
    "30-40": {left: {free_surface: 18.3, cyclohexane_water: 79.3, water_dcm: 64.7}, right: {free_surface: 18.5, cyclohexane_water: 79.7, water_dcm: 65.9}}
  dx0.02:
    "0-10":  {left: {free_surface: 12.3, cyclohexane_water: 16.7, water_dcm: 12.8}, right: {free_surface: 12.2, cyclohexane_water: 17.7, water_dcm: 11.6}}
    "30-40": {left: {free_surface: 19.1, cyclohexane_water: 72.4, water_dcm: 59.7}, right: {free_surface: 19.3, cyclohexane_water: 71.7, water_dcm: 59.8}}
cpu_s:   # user+sys, serial, 2-core shared machine (load average 6-9 for dx0.01, ~4 for dx0.02)
  dx0.01: {cells: 9720, steps: 8008, simulated_s: 40, cpu_s: 827.5, cpu_s_per_sim_s: 20.7}
  dx0.02: {cells: 2430, steps: 8008, simulated_s: 40, cpu_s: 218.3, cpu_s_per_sim_s: 5.46}
