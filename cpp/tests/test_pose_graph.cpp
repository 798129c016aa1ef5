#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "legofn/backend/pose_graph.hpp"
#include "legofn/core/error.hpp"

namespace legofn {
namespace {

Pose make_pose(double x, double y, double yaw) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix();
  T.translation() = Vec3(x, y, 0.0);
  return T;
}

/// A closed square of 4 x 10 one-metre steps; returns the true poses.
std::vector<Pose> square_loop() {
  std::vector<Pose> truth{Pose::Identity()};
  for (int side = 0; side < 4; ++side)
    for (int k = 0; k < 10; ++k) {
      const bool corner = k == 9;
      truth.push_back(truth.back() * make_pose(1.0, 0.0, corner ? M_PI / 2 : 0.0));
    }
  return truth;
}

double max_position_error(const std::vector<Pose>& a, const std::vector<Pose>& b) {
  double worst = 0.0;
  for (size_t i = 0; i < a.size(); ++i)
    worst = std::max(worst, (a[i].translation() - b[i].translation()).norm());
  return worst;
}

Mat6 loop_information() {
  Vec6 sigma;
  sigma << 0.01, 0.01, 0.01, 0.05, 0.05, 0.05;
  return sigma.cwiseInverse().cwiseAbs2().asDiagonal();
}

/// Odometry noisy at exactly the configured sigmas (a consistent model), large enough for the
/// chain to drift by a metre or more around the loop.
PoseGraphConfig noisy_config() {
  PoseGraphConfig config;
  config.odometry_sigma_rotation_rad = 0.01;
  config.odometry_sigma_translation_m = 0.05;
  return config;
}

PoseGraph drifted_chain(const std::vector<Pose>& truth, const PoseGraphConfig& config) {
  std::mt19937 rng(7);
  std::normal_distribution<double> rot(0.0, config.odometry_sigma_rotation_rad);
  std::normal_distribution<double> trans(0.0, config.odometry_sigma_translation_m);
  PoseGraph graph(config);
  Pose T_world_node = truth[0];
  graph.add_node(T_world_node);
  for (size_t i = 1; i < truth.size(); ++i) {
    Pose noise = make_pose(trans(rng), trans(rng), rot(rng));
    noise.translation().z() = trans(rng);
    const Pose T_meas = truth[i - 1].inverse() * truth[i] * noise;
    T_world_node = T_world_node * T_meas;
    graph.add_node(T_world_node);
    graph.add_odometry_edge(static_cast<int>(i - 1), static_cast<int>(i), T_meas);
  }
  return graph;
}

TEST(PoseGraph, LoopEdgePullsDriftedChainBack) {
  const auto truth = square_loop();
  PoseGraph graph = drifted_chain(truth, noisy_config());
  const double drift_before = max_position_error(graph.poses(), truth);
  ASSERT_GT(drift_before, 1.0);

  const int last = graph.size() - 1;
  graph.add_loop_edge(last, 0, truth[last].inverse() * truth[0], loop_information());
  ASSERT_TRUE(graph.optimize());
  // The chain's own noise stays (it is the best estimate given it); the drift does not.
  EXPECT_LT(max_position_error(graph.poses(), truth), 0.5 * drift_before);
  EXPECT_LT((graph.pose(last).translation() - truth[last].translation()).norm(), 0.1);
  EXPECT_TRUE(graph.pose(0).isApprox(truth[0]));  // the first node is the gauge
}

TEST(PoseGraph, GncLossIgnoresOneFalseLoop) {
  const auto truth = square_loop();
  const int last = static_cast<int>(truth.size()) - 1;
  // A false loop: node 25 "matches" node 5 with a 6 m error (similar-looking rows).
  const Pose T_false = truth[25].inverse() * truth[5] * make_pose(6.0, 0.0, 0.3);

  auto solve_with = [&](RobustLoss loss, bool with_false_loop = true) {
    PoseGraphConfig config = noisy_config();
    config.robust_loss = loss;
    PoseGraph graph = drifted_chain(truth, config);
    graph.add_loop_edge(last, 0, truth[last].inverse() * truth[0], loop_information());
    if (with_false_loop) graph.add_loop_edge(25, 5, T_false, loop_information());
    EXPECT_TRUE(graph.optimize());
    return graph;
  };
  const PoseGraph robust = solve_with(RobustLoss::kGnc);
  const PoseGraph plain = solve_with(RobustLoss::kNone);
  const PoseGraph true_loop_only = solve_with(RobustLoss::kNone, false);
  // With the false loop, the robust solution is the one without it; least squares is wrecked.
  EXPECT_LT(max_position_error(robust.poses(), true_loop_only.poses()), 0.02);
  EXPECT_GT(max_position_error(plain.poses(), truth),
            2.0 * max_position_error(robust.poses(), truth));
  // The false loop ends far outside its kernel, the true one inside.
  EXPECT_GT(robust.chi2(robust.edges().back()), 100.0);
  EXPECT_LT(robust.chi2(robust.edges()[robust.edges().size() - 2]), 25.0);
}

TEST(PoseGraph, AReleasedHeadingTakesTheTurnOdometryMissed) {
  const auto truth = square_loop();
  const int last = static_cast<int>(truth.size()) - 1;
  const int corner = 30;  // the step into node 30 turns by 90 deg; odometry measured no turn
  auto solve = [&](bool release) {
    PoseGraph graph;
    Pose T_world_node = truth[0];
    graph.add_node(T_world_node);
    for (int i = 1; i <= last; ++i) {
      Pose T_meas = truth[i - 1].inverse() * truth[i];
      if (i == corner) T_meas.linear().setIdentity();
      T_world_node = T_world_node * T_meas;
      graph.add_node(T_world_node);
      graph.add_odometry_edge(i - 1, i, T_meas);
    }
    graph.add_loop_edge(0, last, truth[0].inverse() * truth[last], loop_information());
    if (release) graph.release_odometry_heading(corner);
    EXPECT_TRUE(graph.optimize());
    return max_position_error(graph.poses(), truth);
  };
  // Released, the loop's 90 deg go into the corner's step and every pose is recovered; held,
  // the robust loss gives the loop up (or it bends the whole square): metres off.
  EXPECT_LT(solve(true), 0.05);
  EXPECT_GT(solve(false), 1.0);
}

TEST(PoseGraph, RejectsBadInput) {
  PoseGraph graph;
  graph.add_node(Pose::Identity());
  EXPECT_THROW(graph.add_odometry_edge(0, 1, Pose::Identity()), InvalidInput);
  graph.add_node(Pose::Identity());
  EXPECT_THROW(graph.add_loop_edge(0, 1, Pose::Identity(), Mat6::Zero()), InvalidInput);
  PoseGraphConfig config;
  config.robust_loss = static_cast<RobustLoss>(42);
  EXPECT_THROW(PoseGraph{config}, InvalidInput);
}

}  // namespace
}  // namespace legofn
