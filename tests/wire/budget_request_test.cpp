// The one mapping from a user's budget request (listen, record, lightstream-client) to the
// receiver's budget: each request's budget, the level named as a level, and the refusals
// (invalid argument, naming the option and the rule) before anything is subscribed.
#include "ls/wire/budget_request.h"

#include <limits>
#include <string>

#include <gtest/gtest.h>

namespace ls::wire {
namespace {

ReceiverBudget mapped(const BudgetRequest& r) {
  Result<ReceiverBudget> b = budgetFromRequest(r);
  EXPECT_TRUE(b.ok()) << (b.ok() ? "" : b.error());
  return b.ok() ? b.value() : ReceiverBudget{};
}

TEST(BudgetRequest, NothingAskedTakesEverythingAsCellLevels) {
  const ReceiverBudget b = mapped({});
  EXPECT_EQ(b.lights, 0u);
  EXPECT_EQ(b.layers, 0);
  EXPECT_EQ(b.level, -1);
  EXPECT_EQ(b.bytesPerSecond, 0.0);
  EXPECT_EQ(b.targetError, 0.0);
  EXPECT_EQ(b.weights, StreamWeights::Cells);
  EXPECT_TRUE(b.adaptLevel);
}

TEST(BudgetRequest, EachRequestMapsToItsBudget) {
  BudgetRequest lights;
  lights.lights = 72;
  EXPECT_EQ(mapped(lights).lights, 72u);
  EXPECT_EQ(mapped(lights).weights, StreamWeights::Cells);
  lights.weights = StreamWeights::Equal;
  EXPECT_EQ(mapped(lights).weights, StreamWeights::Equal);

  // --layers K: layers 0..K, i.e. K + 1 of them, always the equal-power layers
  for (const std::int64_t k : {0, 3, 9}) {
    BudgetRequest r;
    r.layers = k;
    const ReceiverBudget b = mapped(r);
    EXPECT_EQ(b.layers, k + 1) << k;
    EXPECT_EQ(b.level, -1) << k;
    EXPECT_EQ(b.weights, StreamWeights::Equal) << k;
  }
  // --level K: exactly level K, named as a level (not layers K + 1), always cells
  for (const std::int64_t k : {0, 2, 4}) {
    BudgetRequest r;
    r.level = k;
    const ReceiverBudget b = mapped(r);
    EXPECT_EQ(b.level, k) << k;
    EXPECT_EQ(b.layers, 0) << k;
    EXPECT_EQ(b.lights, 0u) << k;
    EXPECT_EQ(b.weights, StreamWeights::Cells) << k;
  }
  BudgetRequest rate;
  rate.bytesPerSecond = 12345.5;
  rate.targetError = 0.004;
  rate.weights = StreamWeights::Equal;
  const ReceiverBudget b = mapped(rate);
  EXPECT_EQ(b.bytesPerSecond, 12345.5);
  EXPECT_EQ(b.targetError, 0.004);
  EXPECT_EQ(b.weights, StreamWeights::Equal);
}

TEST(BudgetRequest, BadRequestsAreRefusedWithTheOptionAndTheRule) {
  struct Case {
    BudgetRequest request;
    std::string says;
  };
  const auto with = [](auto set) {
    BudgetRequest r;
    set(r);
    return r;
  };
  static constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  static constexpr double inf = std::numeric_limits<double>::infinity();
  const Case cases[] = {
      {with([](BudgetRequest& r) { r.lights = -5; }), "--lights -5: N must be >= 1"},
      {with([](BudgetRequest& r) { r.lights = 0; }), "--lights 0: N must be >= 1"},
      {with([](BudgetRequest& r) { r.layers = -3; }), "--layers -3: K must be in 0.."},
      {with([](BudgetRequest& r) { r.layers = kMaxLayerOrLevel + 1; }), "--layers 65536"},
      {with([](BudgetRequest& r) { r.level = -1; }), "--level -1: K must be in 0.."},
      {with([](BudgetRequest& r) { r.level = std::numeric_limits<std::int64_t>::max(); }),
       "--level 9223372036854775807"},
      {with([](BudgetRequest& r) { r.lights = 8, r.layers = 1; }), "give one of"},
      {with([](BudgetRequest& r) { r.layers = 1, r.level = 1; }), "give one of"},
      {with([](BudgetRequest& r) { r.bytesPerSecond = -1.0; }), "--rate -1"},
      {with([](BudgetRequest& r) { r.bytesPerSecond = nan; }), "--rate nan"},
      {with([](BudgetRequest& r) { r.bytesPerSecond = inf; }), "--rate inf"},
      {with([](BudgetRequest& r) { r.targetError = -0.5; }), "--target-error -0.5"},
      {with([](BudgetRequest& r) { r.targetError = nan; }), "--target-error nan"},
      {with([](BudgetRequest& r) { r.layers = 2, r.weights = StreamWeights::Cells; }),
       "--layers takes the equal-power layers"},
      {with([](BudgetRequest& r) { r.level = 2, r.weights = StreamWeights::Equal; }),
       "--level takes a cell-weighted level"},
  };
  for (const Case& c : cases) {
    Result<ReceiverBudget> b = budgetFromRequest(c.request);
    ASSERT_FALSE(b.ok()) << c.says;
    EXPECT_EQ(b.code(), ErrorCode::kInvalidArgument) << b.error();
    EXPECT_NE(b.error().find(c.says), std::string::npos) << b.error();
    EXPECT_EQ(b.error().find('\n'), std::string::npos) << b.error();
  }
  // The bounds themselves are accepted
  EXPECT_TRUE(budgetFromRequest(with([](BudgetRequest& r) { r.lights = 1; })).ok());
  EXPECT_TRUE(budgetFromRequest(with([](BudgetRequest& r) { r.layers = 0; })).ok());
  EXPECT_TRUE(budgetFromRequest(with([](BudgetRequest& r) { r.level = kMaxLayerOrLevel; })).ok());
}

}  // namespace
}  // namespace ls::wire
