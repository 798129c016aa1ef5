# RoboSense RS-LiDAR-16, the paper's sensor: 16 beams, +-15 deg, 2 deg apart
name: rs16
description: "RoboSense RS-LiDAR-16, the paper's sensor: 16 beams, +-15 deg, 2 deg apart"
vertical_angles_deg: [-15.000, -13.000, -11.000, -9.000, -7.000, -5.000, -3.000, -1.000, 1.000, 3.000, 5.000, 7.000, 9.000, 11.000, 13.000, 15.000]
columns: 1800
min_range_m: 0.4
max_range_m: 150.0
scan_period_s: 0.1
mount_height_m: 1.0
