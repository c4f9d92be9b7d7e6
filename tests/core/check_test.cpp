// LS_CHECK / LS_DCHECK (ls/core/check.h, common/core/src/check.cpp): a failed check names its
// file, line and condition and aborts; LS_DCHECK follows the build's LS_DCHECKS setting.
#include "ls/core/check.h"

#include <gtest/gtest.h>

#include "ls/core/light_set.h"

namespace ls {
namespace {

int evaluations = 0;
bool countedTrue() {
  ++evaluations;
  return true;
}

TEST(CheckDeathTest, FailedCheckPrintsWhereAndWhatThenAborts) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const int two = 2;
  EXPECT_DEATH(LS_CHECK(two + 2 == 5), "check_test.cpp:[0-9]+: check failed: two \\+ 2 == 5");
}

TEST(Check, PassingCheckEvaluatesOnceAndContinues) {
  evaluations = 0;
  LS_CHECK(countedTrue());
  EXPECT_EQ(evaluations, 1);
}

TEST(CheckDeathTest, DcheckFollowsTheBuild) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  evaluations = 0;
  LS_DCHECK(countedTrue());
  const bool unused = false;
  if (LS_DCHECK_IS_ON) {
    EXPECT_EQ(evaluations, 1);
    EXPECT_DEATH(LS_DCHECK(unused), "check failed: unused");
  } else {
    EXPECT_EQ(evaluations, 0);  // not evaluated at all
    LS_DCHECK(unused);          // and never fails
  }
}

// LightSet's parallel arrays: a set whose arrays disagree is caught by its own methods where
// DCHECKs are on.
TEST(CheckDeathTest, LightSetArraysOfDifferentLengthAreCaught) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  LightSet broken;
  broken.push({0.0f, 0.0f, 1.0f}, {1.0f, 1.0f, 1.0f});
  broken.rgb.emplace_back(1.0f);
  EXPECT_FALSE(broken.consistent());
  if (LS_DCHECK_IS_ON) {
    EXPECT_DEATH(static_cast<void>(broken.totalRgb()), "consistent\\(\\)");
    EXPECT_DEATH(broken.push({0.0f, 0.0f, 1.0f}, {}), "consistent\\(\\)");
  } else {
    GTEST_SKIP() << "LS_DCHECK is off in this build (Release)";
  }
}

}  // namespace
}  // namespace ls
