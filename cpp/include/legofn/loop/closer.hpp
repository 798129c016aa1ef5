#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "legofn/loop/scan_context.hpp"
#include "legofn/mapping/keyframes.hpp"
#include "legofn/registration/align.hpp"
#include "legofn/registration/result.hpp"

namespace legofn {

/// The loop registration method, or none (no loop closure).
enum class LoopMethod { kNone, kIcp, kPlaneIcp, kGicp, kFasterGicp, kNdt, kFn };
/// Candidate sources: LeGO-LOAM's radius search around the estimate, Scan Context (for drift
/// beyond the radius), or both (distance first).
enum class LoopCandidates { kDistance, kDescriptor, kBoth };

/// The registration method of a loop method (none for kNone).
std::optional<registration::Method> registration_method(LoopMethod method);
std::string to_string(LoopMethod method);
std::string to_string(LoopCandidates candidates);

/// Loop closure (stages 8-9). Defaults follow LeGO-LOAM: 7 m radius, 30 s gap, +-25
/// keyframes of target, ICP fitness score under 0.3 m^2.
struct LoopConfig {
  LoopMethod method = LoopMethod::kFn;  ///< fn: the paper's; icp: LeGO-LOAM's
  LoopCandidates candidates = LoopCandidates::kDistance;
  ScanContextConfig scan_context;
  double descriptor_max_distance = 0.3;  ///< Scan Context distance (0..1) to count as candidate
  double search_radius_m = 7.0;          ///< candidates: the nearest older keyframe within this
  double time_gap_s = 30.0;       ///< candidates must be at least this much older than the query
  double min_interval_s = 1.0;    ///< between attempts (LeGO-LOAM runs loop closure at 1 Hz)
  int target_half_window = 25;    ///< target = keyframes [match - w, match + w] merged
  double target_voxel_m = 0.4;    ///< downsampling of the merged target
  double fitness_gate_m2 = 0.3;   ///< accept when fitness (mean sq. inlier distance) is below
  double min_inlier_ratio = 0.3;  ///< and at least this fraction of the source has a match
  /// and at least min_overlap_ratio of the registered source lies within overlap_distance_m of
  /// the target. The fitness averages over correspondences up to 2 m, so in an orchard a fit
  /// shifted by a tree spacing still scores under 0.3 m^2 (trunks and crowns land near other
  /// trunks and crowns); the share of close points tells it from the true fit.
  double overlap_distance_m = 0.3;
  double min_overlap_ratio = 0.5;
  /// and the registered pose puts the two scans at most this far apart: a loop is a revisit of
  /// the same place. The 7 m search also finds the neighbouring aisle (4.5-6 m, one tree row
  /// between): those views see opposite faces of the row's canopy, and their registration is
  /// off by 0.5-0.8 m (measured on scene3), a wrong constraint. 3 m: under one row spacing.
  double max_loop_distance_m = 3.0;
  /// and the registration ends at most this far (translation) from where it started: the
  /// candidate's guess (odometry's relative pose for a distance candidate, "same place" for a
  /// descriptor one). Correspondences are searched within max_correspondence_distance_m of the
  /// guess; a registration that ends farther away than that has none of its first
  /// correspondences left: it slid along the scene, and where the structure repeats (tree rows,
  /// tree spacing along a row) it stops on an alias that fits as well as the truth. Measured on
  /// the full simulated farm (1.4 km): the first false loop slid 4.3 m from odometry's guess
  /// onto the neighbouring aisle and, enforced, made the next six agree with it; the true loops
  /// of scene1, scene3 and scene2 moved at most 0.44 m. Drift beyond this is the job of a later
  /// loop (each one corrects the estimate the next one starts from), not of one long slide.
  double max_guess_correction_m = 2.0;
  /// Uniqueness (aliasing): a loop that passed every gate is registered again from its pose
  /// shifted by +-uniqueness_shift_m along the match frame's x and y (along and across the
  /// aisle when the robot drives along it). A start that far off still reaches the true fit's
  /// basin when it is the only one (correspondences up to max_correspondence_distance_m); a run
  /// that ends over uniqueness_distinct_m away, under the fitness gate, with an overlap of at
  /// least uniqueness_overlap_ratio times the accepted one's, is a second fit as good: the
  /// scene repeats, the loop is ambiguous and rejected. 1.0: the accepted fit must be the best
  /// one found, else the answer depends on where registration started, not on the data (farm:
  /// aliases at 0.92-1.04 of the accepted overlap; true loops in scene2 and in the periodic
  /// test_pipeline row had a second fit at 0.90-0.97, the walls or row ends still decide); and so
  /// is every later loop whose match lies within target_half_window keyframes of it (its sub-map
  /// overlaps the aliased one; four re-runs can miss the second fit, the place stays aliased). 0
  /// shift disables the test.
  double uniqueness_shift_m = 2.0;
  double uniqueness_distinct_m = 1.0;
  double uniqueness_overlap_ratio = 1.0;
  /// A second fit with over this times the accepted overlap is not an alias but the better fit:
  /// the registration stopped in a wrong basin. The loop is rejected, the place not marked
  /// aliased (farm: aliases at 1.01-1.14 of the accepted overlap; a descriptor start that ended
  /// at 0.63 against a fit at 0.94 marked the place of the farm's true revisits as aliased and
  /// the true loops after it, at fitness 0.05 m^2, were all rejected).
  double uniqueness_wrong_basin_ratio = 1.25;
  double max_correspondence_distance_m = 2.0;
  int max_iterations = 64;
  /// fn only: end with a GICP pass from NDT's result (registration::FnOptions::gicp_polish);
  /// false runs the paper's two steps exactly, for ablations.
  bool fn_gicp_polish = true;
  /// Loop factor information: the registration's Hessian when true (and positive definite),
  /// else isotropic with the fitness as variance, as LeGO-LOAM does.
  bool use_registration_information = true;
  /// The Hessian counts every point as an independent measurement, so from thousands of points
  /// it claims sub-millimetre and sub-milliradian precision, while registered loop poses are
  /// off the truth by centimetres (measured on the simulated cuts: 0.02-0.09 m, 0.005-0.02 rad;
  /// correlated errors: canopy sway, downsampling, the drifted target). Such a loop bends the
  /// odometry chain to its own error. The Hessian is scaled down (its shape kept, e.g. weak
  /// along an aisle) until no direction is more certain than these sigmas; 0 leaves it as is.
  double information_min_sigma_translation_m = 0.05;
  double information_min_sigma_rotation_rad = 0.005;
  /// Agreement with odometry: a loop may move the query's estimate by at most
  /// agreement_allowance_m + agreement_drift_ratio * (distance travelled from match to query
  /// among structure) + agreement_weak_drift_ratio * (distance travelled through heading-weak
  /// keyframes), the drift odometry can have accumulated; a larger correction is a wrong
  /// registration. In orchards the typical wrong one is aliasing by one or two row spacings
  /// (4-10 m) from a descriptor match. LiDAR odometry among structure drifts ~1-2 % of the
  /// distance (true loops on the simulated scenes corrected under 0.3 %); on bare ground, where
  /// the motion model carries the estimate, more. With 5 % everywhere, 6 descriptor aliases
  /// 4.3-9.5 m off passed on the simulated farm, each after ~180 m of well-observed rows.
  double agreement_allowance_m = 1.0;
  double agreement_drift_ratio = 0.02;
  double agreement_weak_drift_ratio = 0.05;
  /// and it may turn the query's heading by at most heading_allowance_rad +
  /// heading_drift_rad_per_m * (distance travelled): the heading of LiDAR odometry among
  /// structure drifts by well under a degree per 100 m (simulated scenes: loops corrected it by
  /// under 0.6 deg), while a flipped descriptor match claims 180 deg.
  double heading_allowance_rad = 0.05;
  double heading_drift_rad_per_m = 0.0005;
  /// Unless the heading was lost in a turn odometry could not see (bare ground, no structure in
  /// range: Keyframe::heading_weak). Then the loop's correction is a rotation of the trajectory
  /// after that turn about a point in it: from the heading correction dpsi and the position
  /// correction c the point is p* = p_q - (R(dpsi) - I)^-1 c. A heading lost in pieces along a
  /// stretch of consecutive heading-weak keyframes (a bare road, then its corner) composes to a
  /// rotation about a point in the stretch's convex hull, so the loop agrees when p* lies within
  /// agreement_allowance_m + agreement_weak_drift_ratio * (travelled since the stretch) /
  /// |2 sin(dpsi / 2)| (drift, through (R - I)^-1) + heading_pivot_radius_m of such a hull (a
  /// turn's arc bulges by about its radius, 4-8 m for headland turns). Such a loop is accepted
  /// once a second one within time_gap_s claims the same correction (within
  /// agreement_allowance_m and heading_allowance_rad at its query): over a farm hundreds of
  /// descriptor matches pass the fitness gates by aliasing and some land near some heading-weak
  /// stretch (simulated farm: 9 of 791 without this, two of them 180 deg flips), while the true
  /// ones after an unseen turn came every 1-2 s with the same correction. The pose graph then
  /// frees the stretch's odometry headings (PoseGraph::release_odometry_heading). 0: no pivots.
  double heading_pivot_radius_m = 5.0;
};

/// The gate that decided a loop candidate (kAccepted when every gate passed).
enum class LoopRule {
  kAccepted,
  kTooFewPoints,        ///< source or target too small to register
  kRegistrationFailed,  ///< the registration threw on degenerate input
  kNotConverged,
  kFitness,       ///< fitness_gate_m2
  kInliers,       ///< min_inlier_ratio
  kOverlap,       ///< min_overlap_ratio
  kNotARevisit,   ///< max_loop_distance_m
  kSlid,          ///< max_guess_correction_m
  kOdometry,      ///< disagrees with odometry (agreement_*, heading_*)
  kAliasedPlace,  ///< near a place an earlier loop found ambiguous
  kAmbiguous,     ///< the uniqueness test: a distinct fit as good (aliased rows)
  kWrongBasin,    ///< the uniqueness test: a distinct fit much better
};
std::string to_string(LoopRule rule);

/// A gate's verdict: the rule that failed (or kAccepted) and the numbers, for loops.csv.
struct GateVerdict {
  LoopRule rule = LoopRule::kAccepted;
  std::string detail;
  bool passed() const { return rule == LoopRule::kAccepted; }
};

/// One loop candidate that was registered, accepted or not (every one is reported).
struct LoopEvent {
  int query_scan = 0;  ///< input scan index of the current keyframe
  int match_scan = 0;  ///< input scan index of the matched older keyframe
  std::string method;
  std::string candidate;  ///< "distance" or "descriptor": which search proposed it
  double fitness = 0.0;
  std::size_t inliers = 0;
  Pose T_match_query = Pose::Identity();  ///< registered (identity when it did not run)
  /// The loop factor's information when accepted (as added to the pose graph), else zero.
  Mat6 information = Mat6::Zero();
  bool accepted = false;
  LoopRule rule = LoopRule::kAccepted;  ///< the gate that rejected it, or kAccepted
  std::string reason;                   ///< why it was accepted or rejected, with the numbers
  double time_ms = 0.0;
};

/// What an accepted loop adds to the pose graph.
struct LoopConstraint {
  int query_keyframe = 0;
  int match_keyframe = 0;
  Pose T_match_query = Pose::Identity();
  Mat6 information = Mat6::Identity();
  /// The heading-weak keyframes where the loop found the heading lost (LoopConfig::
  /// heading_pivot_radius_m): their odometry factors should not hold the heading.
  std::vector<int> heading_released;
};

struct LoopAttempt {
  LoopEvent event;
  std::optional<LoopConstraint> constraint;  ///< set when accepted
  bool ambiguous = false;  ///< rejected by the uniqueness test: the match's place is aliased
};

/// Registers source onto target: registration::align bound to a method, or a test double.
using RegisterFn = std::function<registration::RegistrationResult(
    const PointCloud& source, const PointCloud& target, const registration::RegistrationOptions&)>;

class LoopCloser {
 public:
  LoopCloser(const LoopConfig& config, RegisterFn register_fn);

  /// Looks for a loop from keyframe `query` (the newest; keyframes are added in order):
  /// candidate search, target sub-map, registration, gates. Every registered candidate is one
  /// attempt; the search stops at the first accepted one. Empty when there is no candidate or
  /// the last attempt was under min_interval_s ago.
  std::vector<LoopAttempt> try_close(const std::vector<Keyframe>& keyframes, int query);

 private:
  struct Candidate {
    int match = 0;
    std::string source;                           ///< "distance" or "descriptor"
    Pose T_match_query_guess = Pose::Identity();  ///< registration starts here
    double descriptor_distance = 0.0;
  };
  std::vector<Candidate> find_candidates(const std::vector<Keyframe>& keyframes, int query);
  /// The one register-and-gate path every candidate goes through.
  /// aliased: a keyframe within target_half_window of the match whose loop was ambiguous, or -1.
  LoopAttempt register_candidate(const std::vector<Keyframe>& keyframes, int query,
                                 const Candidate& candidate, int aliased) const;
  /// The registration gates: the first that fails, or a pass.
  GateVerdict rejection(const registration::RegistrationResult& r, std::size_t source_size,
                        double overlap_ratio, double guess_correction_m) const;
  /// The uniqueness test: kAmbiguous (a second fit as good: the place is aliased) or
  /// kWrongBasin (a much better one: this registration only is wrong), or a pass.
  GateVerdict ambiguity(const PointCloud& source, const PointCloud& target,
                        const registration::RegistrationOptions& options,
                        const registration::RegistrationResult& accepted, double overlap) const;
  LoopConstraint constraint(const registration::RegistrationResult& r, int query, int match) const;

  /// A loop that needs a pivot, waiting for a second one to confirm its correction.
  struct PivotClaim {
    double timestamp_s = 0.0;
    Pose T_world_query;       ///< the query's estimate when it was registered
    Pose T_world_query_loop;  ///< where the loop puts it
  };
  /// True when `claim` (a pivot loop) makes the correction pending_ made.
  bool confirms(const PivotClaim& claim) const;

  LoopConfig config_;
  RegisterFn register_;
  std::optional<PivotClaim> pending_;
  ScanContextDatabase descriptors_;  ///< one entry per keyframe, same index
  std::optional<double> last_attempt_s_;
  std::vector<int> aliased_matches_;  ///< match keyframes of ambiguous loops (aliased places)
};

}  // namespace legofn
