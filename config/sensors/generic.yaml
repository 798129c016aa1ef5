# Any spinning LiDAR whose points carry a ring (laser index) field: rows come from the ring,
# the vertical angles are measured from the data (median elevation per ring) at load time.
name: generic
description: "Any spinning LiDAR with a ring field; vertical angles are measured from the data"
vertical_angles_deg: []
columns: 1800
min_range_m: 0.5
max_range_m: 120.0
scan_period_s: 0.1
mount_height_m: 1.0
