#include <gtest/gtest.h>

#include "legofn/core/version.hpp"

TEST(Version, IsSemver) {
  const std::string v = legofn::version();
  EXPECT_EQ(std::count(v.begin(), v.end(), '.'), 2);
}
