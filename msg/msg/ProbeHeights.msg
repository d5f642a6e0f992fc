# Interface elevations at one wave probe, in the tank frame (x along the tank from the left wall, z up from the bottom), SI units.
string name                # probe name from the configuration
float64 x                  # m, probe position along the tank
string[] interfaces        # interface names, free surface first, then downward, e.g. "free_surface", "cyclohexane/water"
float64[] elevation        # m above the tank bottom where the smoothed colour crosses 0.5; NaN when not found
bool[] found               # false where elevation is NaN (interface not found in the probe strip)
float64[] rest_level       # m, level of that interface at rest
