# Interface heights at every wave probe of the tank, at one simulation instant.
# The arrays of each probe are parallel: interfaces[i], elevation[i], found[i], rest_level[i].
std_msgs/Header header     # stamp = simulation time (s, ns); frame_id = tank frame (x along the tank from the left wall, z up from the bottom, m)
ProbeHeights[] probes      # one entry per configured probe, in configuration order; lengths and heights in m
