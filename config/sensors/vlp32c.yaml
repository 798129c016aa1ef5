# Velodyne VLP-32C (Ultra Puck): 32 beams, -25 to +15 deg, non-uniform
name: vlp32c
description: "Velodyne VLP-32C (Ultra Puck): 32 beams, -25 to +15 deg, non-uniform"
vertical_angles_deg: [-25.000, -15.639, -11.310, -8.843, -7.254, -6.148, -5.333, -4.667, -4.000, -3.667, -3.333, -3.000, -2.667, -2.333, -2.000, -1.667, -1.333, -1.000, -0.667, -0.333, 0.000, 0.333, 0.667, 1.000, 1.333, 1.667, 2.333, 3.333, 4.667, 7.000, 10.333, 15.000]
columns: 1800
min_range_m: 1.0
max_range_m: 200.0
scan_period_s: 0.1
mount_height_m: 1.8
