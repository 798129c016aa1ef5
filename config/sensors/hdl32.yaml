# Velodyne HDL-32E: 32 beams, -30.67 to +10.67 deg, 1.33 deg apart
name: hdl32
description: "Velodyne HDL-32E: 32 beams, -30.67 to +10.67 deg, 1.33 deg apart"
vertical_angles_deg: [-30.670, -29.336, -28.003, -26.669, -25.336, -24.002, -22.669, -21.335, -20.002, -18.668, -17.335, -16.001, -14.667, -13.334, -12.000, -10.667, -9.333, -8.000, -6.666, -5.333, -3.999, -2.665, -1.332, 0.002, 1.335, 2.669, 4.002, 5.336, 6.669, 8.003, 9.336, 10.670]
columns: 2169
min_range_m: 1.0
max_range_m: 100.0
scan_period_s: 0.1
mount_height_m: 1.8
