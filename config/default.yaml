# LeGO-LOAM-FN default configuration: every parameter with its default.
# The defaults are defined once, in the C++ config structs (cpp/include/legofn/<stage>/, where each
# field is documented); this file mirrors them (a test checks it) and documents the layout.
# Override any subset with `legofn run --config FILE` or legofn.Pipeline(config=...).
# Units are in the names: _m metres, _rad radians, _s seconds, _m2 square metres.

# Stages 1-4 (frontend/frontend.hpp): range image, ground segmentation, clustering (clusters under
# min_cluster_points are dropped, paper step 1), edge/planar features, de-skewing.
frontend:
  clustering:
    angle_threshold_rad: 0.1745
    min_cluster_points: 30
    span_min_points: 5
    span_min_rows: 3
    vertical_span_exception: false
  deskew: true
  features:
    edge_threshold: 0.1
    ground_column_stride: 5
    half_window: 5
    less_flat_voxel_m: 0.2
    max_column_gap: 10
    max_flat_per_sector: 4
    max_less_sharp_per_sector: 20
    max_sharp_per_sector: 2
    min_cut_surface_m: 0.3
    occlusion_jump_m: 0.3
    max_incidence_rad: 1.2217
    planar_threshold: 0.1
    sectors: 6
  ground:
    max_beam_elevation_rad: 0.0
    max_row_gap: 2
    max_slope_rad: 0.1745
    sensor_pitch_rad: 0.0
  range_image:
    elevation_tolerance_rad: 0.035

# Stage 7 (dynamic/dynamic_removal.hpp, paper step 2): a keyframe cluster is dynamic when few of its
# points have support in the loop clouds of the latest submap_keyframes keyframes and many lie
# where one of the free_space_keyframes latest keyframes' full scans saw through (a longer
# return, or within no_return_max_range_m no return in the pixel and no_return_window_columns
# neighbours each side), or when at least strong_free_ratio (> 1: never) of them lie in free
# voxels (below) whatever their support; it is removed (with the edge/planar features within feature_radius_m) from what
# enters the map and loop registration. Free space is also kept as voxels (free_space_voxels,
# dynamic/free_space_map.hpp): every keyframe's beams (one per free_space_ray_voxel_m of returns,
# no-return beams traced no_return_ray_m) mark the free_space_voxel_m voxels they passed, stopping
# free_space_hit_margin_m before their return and sparing voxels within
# free_space_hit_inflation_voxels of their own scan's returns, traced up to free_space_max_range_m; a point is free when its voxel
# (and with free_space_neighbours its six neighbours) was passed by one of the latest
# free_space_window_keyframes keyframes since the last loop correction. final_pass: at the end of
# the run the free space of all keyframes and of every final_scan_stride-th scan between them (0:
# keyframes only) at their final poses judges every keyframe's clusters again (final_max_points
# per keyframe; dynamic at final_min_free_ratio of points in voxels passed by at least
# final_min_passed_per_hit scans per scan with a return there), and the map loses the points
# within final_radius_m of what it found (a vehicle parked, then driven away).
dynamic_removal:
  enabled: true
  feature_radius_m: 0.3
  final_max_points: 6000
  final_min_free_ratio: 0.5
  final_min_passed_per_hit: 1.0
  final_pass: true
  final_radius_m: 0.25
  final_scan_stride: 0
  free_space_hit_inflation_voxels: 1
  free_space_hit_margin_m: 0.4
  free_space_keyframes: 10
  free_space_max_range_m: 30.0
  free_space_neighbours: true
  free_space_ray_voxel_m: 0.2
  free_space_voxel_m: 0.2
  free_space_voxels: true
  free_space_window_keyframes: 60
  max_support_ratio: 0.3
  min_cluster_points: 10
  min_free_ratio: 0.5
  no_return_max_range_m: 40.0
  no_return_ray_m: 20.0
  no_return_window_columns: 1
  see_through_margin_m: 0.6
  strong_free_ratio: 1.1
  submap_keyframes: 10
  support_radius_m: 0.3

# Stages 8-9 (loop/closer.hpp): method none|icp|gicp|fn|...; candidates distance|descriptor|both.
# distance: the nearest keyframe within search_radius_m and older than time_gap_s (LeGO-LOAM:
# 7 m, 30 s, +-25 keyframes, 0.3); descriptor: the Scan Context match older than time_gap_s
# within descriptor_max_distance, for drift beyond the radius. Each is registered against the
# keyframes around it (older than time_gap_s) and accepted under fitness_gate_m2,
# min_inlier_ratio, min_overlap_ratio (share within overlap_distance_m), when the registered
# scans are at most max_loop_distance_m apart (a revisit, not the next aisle), when the
# registration ends at most max_guess_correction_m from its guess (a longer slide along repeated
# rows ends on an alias), and when it moves the estimate by at most agreement_allowance_m +
# agreement_drift_ratio * distance travelled among structure + agreement_weak_drift_ratio *
# distance through heading-weak keyframes (bare ground), turns it by at most
# heading_allowance_rad + heading_drift_rad_per_m * distance travelled, unless a turn odometry did not see (its heading
# from the motion model) explains the correction: a rotation about a point within
# heading_pivot_radius_m (plus the allowance and drift) of it; its odometry heading is then
# released in the pose graph (0: no such loops). Uniqueness: re-registered from +-uniqueness_shift_m
# along x and y, no other converged fit over uniqueness_distinct_m away may reach
# uniqueness_overlap_ratio of its overlap (a repeated scene: ambiguous); a match within
# target_half_window keyframes of an ambiguous one is rejected too (the place is aliased). A
# second fit over uniqueness_wrong_basin_ratio times the overlap is the better fit: the loop is
# rejected (a wrong basin), the place not marked aliased.
# Loop factors carry the registration's Hessian, scaled down so that no direction is more certain
# than information_min_sigma_translation_m / information_min_sigma_rotation_rad.
# fn_gicp_polish: fn ends with a GICP pass from NDT's result (false: the paper's fn exactly).
loop:
  agreement_allowance_m: 1.0
  agreement_drift_ratio: 0.02
  agreement_weak_drift_ratio: 0.05
  candidates: distance
  descriptor_max_distance: 0.3
  fitness_gate_m2: 0.3
  fn_gicp_polish: true
  heading_allowance_rad: 0.05
  heading_drift_rad_per_m: 0.0005
  heading_pivot_radius_m: 5.0
  information_min_sigma_rotation_rad: 0.005
  information_min_sigma_translation_m: 0.05
  max_correspondence_distance_m: 2.0
  max_guess_correction_m: 2.0
  max_iterations: 64
  max_loop_distance_m: 3.0
  method: fn
  min_inlier_ratio: 0.3
  min_overlap_ratio: 0.5
  min_interval_s: 1.0
  overlap_distance_m: 0.3
  scan_context:
    lidar_height_m: 2.0
    max_radius_m: 60.0
    ring_key_candidates: 10
    rings: 20
    search_ratio: 0.1
    sectors: 60
  search_radius_m: 7.0
  target_half_window: 25
  target_voxel_m: 0.4
  uniqueness_distinct_m: 1.0
  uniqueness_overlap_ratio: 1.0
  uniqueness_wrong_basin_ratio: 1.25
  uniqueness_shift_m: 2.0
  time_gap_s: 30.0
  use_registration_information: true

# Downsampling of the output map (Pipeline.map()).
map_voxel_m: 0.2

# Stage 6 (mapping/mapping.hpp, keyframes.hpp): scan-to-sub-map matching against the latest
# submap_keyframes keyframes; a keyframe every keyframes.distance_m or keyframes.angle_rad.
mapping:
  convergence_rotation_rad: 0.0001
  convergence_translation_m: 0.0005
  degeneracy_eigenvalue: 10.0
  edge_linearity: 3.0
  edge_weight: 0.01
  huber_delta_m: 0.1
  keyframes:
    angle_rad: 0.2
    distance_m: 0.5
    edge_voxel_m: 0.2
    loop_voxel_m: 0.4
    scan_max_edge_points: 1500
    scan_max_surf_points: 3000
    surf_voxel_m: 0.4
  lm_damping: 0.001
  max_iterations: 10
  max_neighbor_distance_m: 1.0
  max_plane_residual_m: 0.2
  min_correspondences: 30
  num_neighbors: 5
  prior_eigenvalue: 100.0
  reuse_rotation_rad: 0.0002
  reuse_translation_m: 0.002
  submap_keyframes: 50
  turn_rate_decay_s: 2.0

# Scans with fewer edge + planar features are not matched: their pose is extrapolated.
min_feature_points: 50

# Stage 5 (odometry/odometry.hpp): two-step Levenberg-Marquardt scan-to-scan odometry.
odometry:
  constant_velocity_prior: true
  convergence_rotation_rad: 1.0e-05
  convergence_translation_m: 1.0e-05
  degeneracy_eigenvalue_min: 1.0
  edge_degeneracy_eigenvalue_min: 5.0
  huber_threshold_m: 0.1
  max_correspondence_distance_m: 5.0
  max_ground_tilt_rad: 0.35
  max_iterations: 25
  max_rounds: 3
  max_row_gap: 2
  reassociate_every: 5
  round_rotation_rad: 0.0017
  round_translation_m: 0.01

# Stage 10 (backend/pose_graph.hpp): SE(3) relative-pose factors solved with Ceres; robust loss
# on loop factors (gnc = graduated non-convexity Geman-McClure, cauchy, huber, none).
# released_heading_sigma_rad: the heading sigma of an odometry step a loop found a turn lost in.
pose_graph:
  gnc_step: 1.4
  max_iterations: 50
  odometry_sigma_rotation_rad: 0.002
  odometry_sigma_translation_m: 0.02
  released_heading_sigma_rad: 1.0
  robust_loss: gnc
  robust_scale: 4.0
