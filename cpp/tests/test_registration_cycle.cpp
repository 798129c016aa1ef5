// The Gauss-Newton loop of the registration methods stops on a limit cycle of its
// associations, as it does on a fixed point.
#include <gtest/gtest.h>

#include "registration/optimizer.hpp"

namespace legofn::registration::detail {
namespace {

/// One term pulling tx towards a target that depends on which side of 0.5 mm tx is: left of it
/// the association says 1 mm, right of it 0 mm, so Gauss-Newton jumps between 0 and 1 mm for
/// ever (two correspondences that flip at the pose the rest agree on).
struct FlippingProblem {
  double target_m = 0.0;
  void associate(const Pose& T, int, bool) { target_m = T.translation().x() < 5e-4 ? 1e-3 : 0.0; }
  void linearize(std::size_t, const Pose& T, LinearSystem& acc) const {
    acc.H += Mat6::Identity();
    acc.b(3) += T.translation().x() - target_m;  // dx = -b: straight to the target
    acc.count += 6;
  }
};

TEST(GaussNewton, ALimitCycleOfItsAssociationsWithinMillimetresHasConverged) {
  RegistrationOptions options;
  options.max_iterations = 64;
  FlippingProblem cycling;
  const RegistrationResult r = gauss_newton(cycling, 1, options);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.iterations, 20);
  EXPECT_NEAR(r.T_target_source.translation().x(), 5e-4, 6e-4);

  // A cycle wider than kCycleFactor times the thresholds is not convergence.
  options.translation_eps_m = 1e-5;  // 1 mm apart > 20 x 0.01 mm
  FlippingProblem wide;
  const RegistrationResult w = gauss_newton(wide, 1, options);
  EXPECT_FALSE(w.converged);
  EXPECT_EQ(w.iterations, 64);
}

}  // namespace
}  // namespace legofn::registration::detail
