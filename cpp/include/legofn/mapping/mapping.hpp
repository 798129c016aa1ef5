#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "legofn/core/types.hpp"
#include "legofn/mapping/keyframes.hpp"
#include "legofn/util/kdtree.hpp"

namespace legofn {

/// Scan-to-sub-map mapping (stage 6, LOAM's mapping step as LeGO-LOAM runs it).
struct MappingConfig {
  KeyframeConfig keyframes;
  int submap_keyframes = 50;  ///< the sub-map is the latest N keyframes: bounded, whatever the map
  int max_iterations = 10;
  int num_neighbors = 5;                 ///< per feature point, as in LOAM
  double max_neighbor_distance_m = 1.0;  ///< farthest of the neighbours, else no match
  double max_plane_residual_m = 0.2;     ///< every neighbour this close to the fitted plane
  double edge_linearity = 3.0;           ///< neighbours form a line when l0 > ratio * l1
  double huber_delta_m = 0.1;            ///< residuals beyond this are down-weighted
  /// Information of a point-to-line (edge) match relative to a point-to-plane one. Edges in an
  /// orchard are silhouettes (trunk flanks, crown outlines): occlusion boundaries whose place on
  /// the object moves with the viewpoint, and the sub-map's were laid down from earlier, trailing
  /// viewpoints, so matching them pulls each scan back towards the keyframes: towards zero
  /// motion. Surfaces (crowns, trunk faces, ground) are fixed in the world. Measured on a
  /// simulated straight 29 m drive between tree rows (rs16, 300 sweeps), Sim(3) scale:
  /// noise-free, seed 0, weight 9 / 1 / 0.09 / 0.01 / 1e-4: 1.0143 / 1.0080 / 1.0013 / 1.0005 /
  /// 1.0002; seeds 0-2 at 1 and 0.01: 1.0080, 1.0064, 1.0052 and 1.0005, 1.0002, 0.9995; default
  /// realism: 1.0046, 1.0078, 1.0057 and 1.0016, 1.0001, 1.0012 (path length over 2 s steps
  /// 0.9963, 0.9917, 0.9956 and 0.9992, 0.9992, 1.0004). Ground matches are not the cause
  /// here: leaving them out of mapping, or restricting them to (z, roll, pitch), moved the scale
  /// by at most 0.0004 (seed 0 at weight 1, both realisms). 0.01 keeps the edges as a weak
  /// constraint for scenes with few surfaces.
  double edge_weight = 0.01;
  /// Directions of J^T J (unit-weight residuals) with an eigenvalue below this are frozen
  /// (LOAM's test), on unit-free equations: rotations times the matches' RMS distance from the
  /// sensor, so an eigenvalue counts matches for rotations as for translations (LOAM mixed m
  /// and rad, and a yaw seen only through ground bumps passed as well observed). 10 ~ ten
  /// well-placed matches along that direction: LOAM's 100 froze the along-row axis of orchard
  /// scans whose trunks give only ~50 edge matches.
  double degeneracy_eigenvalue = 10.0;
  /// Weakly constrained directions (eigenvalue between degeneracy_eigenvalue and this) take the
  /// constant-velocity prediction as a prior whose information fills theirs up to this value:
  /// bare bumpy ground gives (x, y, yaw) eigenvalues of 10-60 that are noise, not geometry
  /// (simulated farm road: 0.2-1 m step errors), while orchard scans keep >= 100 and are left
  /// as they were. A soft band rather than LOAM's hard 100, which froze a turn at the wrong
  /// velocity. <= degeneracy_eigenvalue: off.
  double prior_eigenvalue = 100.0;
  /// The prediction's turn rate decays towards zero with this time constant (s): a weakly
  /// observed heading follows "keeps its course" more than "keeps turning". Held at its last
  /// value (pure constant velocity), one spurious 0.5-1 deg step on bare ground became a turn
  /// held for 80 sweeps (farm road, vlp16: 100 deg of false heading in 8 s). 2 s is about a
  /// headland turn's length: 0.5 s cut real turns short where the heading is weakly observed
  /// (farm corner at scan 1400: 16-39 deg lost). Translation keeps constant velocity.
  /// <= 0: no decay.
  double turn_rate_decay_s = 2.0;
  double lm_damping = 1e-3;  ///< Levenberg-Marquardt lambda, relative to diag(H)
  double convergence_translation_m = 5e-4;
  double convergence_rotation_rad = 1e-4;
  int min_correspondences = 30;  ///< fewer matches: the guess is kept
  /// LM steps re-use the correspondences (fitted lines and planes) found at an earlier pose
  /// while the pose stays this close to it: the KD-tree searches are most of mapping's time, and
  /// a shift well under the point noise (~1 cm) finds the same neighbourhoods. 0: search every
  /// step. Measured on the accuracy test's orchard cut: 2 cm saved a third of mapping's CPU but
  /// moved the trajectory (ATE with loop closure by 5 cm, a different loop accepted); 2 mm keeps
  /// every ATE within 1 cm and the same loops.
  double reuse_translation_m = 0.002;
  double reuse_rotation_rad = 0.0002;  ///< 2 mm at 10 m
};

/// The features of the sub-map in the world frame with their KD-trees, rebuilt when a keyframe
/// is added or the keyframe poses are corrected.
class SubMap {
 public:
  SubMap() = default;
  SubMap(PointCloud edge_world, PointCloud surf_world);
  SubMap(const SubMap&) = delete;
  SubMap& operator=(const SubMap&) = delete;

  /// The latest config.submap_keyframes keyframes, downsampled like the keyframes themselves.
  static std::unique_ptr<SubMap> from_keyframes(const std::vector<Keyframe>& keyframes,
                                                const MappingConfig& config);

  const PointCloud& edge() const { return edge_; }
  const PointCloud& surf() const { return surf_; }
  const KdTree& edge_tree() const { return *edge_tree_; }
  const KdTree& surf_tree() const { return *surf_tree_; }

 private:
  PointCloud edge_, surf_;
  std::unique_ptr<KdTree> edge_tree_, surf_tree_;  // refer to edge_ and surf_
};

struct MappingResult {
  Pose T_world_lidar = Pose::Identity();
  bool matched = false;     ///< false: too few correspondences, T_world_lidar is the guess
  bool degenerate = false;  ///< some direction was frozen by the eigenvalue test
  int iterations = 0;
  int num_edge_matches = 0;
  int num_surf_matches = 0;
  Vec6 eigenvalues = Vec6::Zero();  ///< of the unit-free J^T J, first iteration, ascending
  /// Marginal information of the heading (rotation about world z) in the same unit-free
  /// equations: 1 / (H_z^-1)_yaw, 0 when the heading is unobserved (or nothing was matched).
  /// Below prior_eigenvalue the heading leans on the motion model: a turn seen only through
  /// bare ground is not measured, which loop closure may later correct (LoopConfig).
  double heading_information = 0.0;
};

/// Refines T_world_lidar by Levenberg-Marquardt on point-to-line (edge) and point-to-plane
/// (surf) distances against the sub-map. Correspondences are re-found when an LM step moved the
/// pose beyond reuse_translation_m or reuse_rotation_rad since they were found. Directions the
/// degeneracy test freezes keep T_world_lidar_predicted (the constant-velocity prediction) when
/// given, else the guess; weakly observed ones take it as a prior (prior_eigenvalue) whose
/// information is scaled by prediction_weight (how much the prediction is worth, 1 at the
/// sensor's own rate).
MappingResult match_scan_to_map(const PointCloud& edge_lidar, const PointCloud& surf_lidar,
                                const SubMap& submap, const Pose& T_world_lidar_guess,
                                const MappingConfig& config,
                                const std::optional<Pose>& T_world_lidar_predicted = std::nullopt,
                                double prediction_weight = 1.0);

}  // namespace legofn
