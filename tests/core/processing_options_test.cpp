// ls/core/processing_options.h and names.h: the processing defaults named once, the one builder
// of FrameProcessorOptions, and every enum's name table.
#include "ls/core/processing_options.h"

#include <set>
#include <string>

#include <gtest/gtest.h>

#include "ls/core/animation.h"
#include "ls/core/light_count.h"
#include "ls/core/names.h"

namespace ls {
namespace {

// The defaults every command starts from (issue 11's choices and the paper's map and rate).
TEST(ProcessingOptions, DefaultsAreTheNamedOnes) {
  EXPECT_EQ(kDefaultPolar, (PolarSize{360, 90}));
  EXPECT_EQ(kDefaultFps, kPaperFps);
  EXPECT_EQ(kDefaultMethod, Method::Standard);
  EXPECT_EQ(kDefaultPattern, Pattern::Sobol);
  EXPECT_EQ(kDefaultWeighting, Weighting::Cells);
  EXPECT_EQ(kDefaultFilter, FilterChoice::Fir);
  EXPECT_EQ(kDefaultLightCount, 72u);

  const ProcessingOptions p;
  EXPECT_EQ(p.polar, kDefaultPolar);
  EXPECT_EQ(p.fps, kDefaultFps);
  EXPECT_EQ(p.lights, kDefaultLightCount);
  EXPECT_EQ(p.method, kDefaultMethod);
  EXPECT_EQ(p.pattern, kDefaultPattern);
  EXPECT_EQ(p.weighting, kDefaultWeighting);
  EXPECT_EQ(p.filter, kDefaultFilter);
  EXPECT_EQ(p.cellDirection, kDefaultCellDirection);

  // The builder at the defaults is FrameProcessorOptions' own defaults (one set, not two).
  const FrameProcessorOptions built = frameProcessorOptions(p);
  const FrameProcessorOptions plain;
  EXPECT_EQ(built.sample.count, plain.sample.count);
  EXPECT_EQ(built.sample.method, plain.sample.method);
  EXPECT_EQ(built.sample.pattern, plain.sample.pattern);
  EXPECT_EQ(built.weighting, plain.weighting);
  EXPECT_EQ(built.cells.direction, plain.cells.direction);
  EXPECT_EQ(built.filter.fps, plain.filter.fps);
  EXPECT_EQ(built.filter.kind, plain.filter.kind);
  EXPECT_EQ(built.filter.kind, FilterKind::PaperFir21Hz);
  EXPECT_EQ(built.cellSampleExponent, plain.cellSampleExponent);
  EXPECT_TRUE(built.levels.empty());
}

TEST(ProcessingOptions, BuilderCarriesEveryChoice) {
  ProcessingOptions p;
  p.lights = 216;
  p.method = Method::Havran;
  p.pattern = Pattern::HaltonRelaxed;
  p.weighting = Weighting::Equal;
  p.cellDirection = CellDirection::Sampled;
  p.fps = 30.0;
  FrameProcessorOptions po = frameProcessorOptions(p);
  EXPECT_EQ(po.sample.count, 216u);
  EXPECT_EQ(po.sample.method, Method::Havran);
  EXPECT_EQ(po.sample.pattern, Pattern::HaltonRelaxed);
  EXPECT_EQ(po.weighting, Weighting::Equal);
  EXPECT_EQ(po.cells.direction, CellDirection::Sampled);
  EXPECT_EQ(po.filter.fps, 30.0);
  EXPECT_EQ(po.filter.kind, FilterKind::DesignedFir);  // fir away from 21 fps: designed
  p.filter = FilterChoice::Iir;
  EXPECT_EQ(frameProcessorOptions(p).filter.kind, FilterKind::Iir);
  p.filter = FilterChoice::None;
  EXPECT_EQ(frameProcessorOptions(p).filter.kind, FilterKind::None);
}

// Every table: names unique and non-empty, name -> value -> name round-trips through the
// enum's own functions, and a name not in the table is refused.
template <class E, class NameFn, class ParseFn>
void expectRoundTrip(NameTable<E> table, NameFn nameFn, ParseFn parseFn, std::size_t size) {
  EXPECT_EQ(table.size(), size);
  std::set<std::string> names;
  std::set<int> values;
  for (const NamedValue<E>& n : table) {
    EXPECT_FALSE(n.name.empty());
    EXPECT_TRUE(names.insert(std::string(n.name)).second) << n.name;
    EXPECT_TRUE(values.insert(static_cast<int>(n.value)).second) << n.name;
    EXPECT_EQ(nameFn(n.value), n.name);
    const auto parsed = parseFn(n.name);
    ASSERT_TRUE(parsed.has_value()) << n.name;
    EXPECT_EQ(*parsed, n.value);
    EXPECT_EQ(valueNamed(table, n.name), n.value);
    EXPECT_FALSE(parseFn(std::string(n.name) + "x").has_value());
  }
  EXPECT_FALSE(parseFn("").has_value());
  EXPECT_NE(joinNames(table).find(std::string(table.front().name)), std::string::npos);
}

TEST(NameTables, EveryEnumRoundTrips) {
  expectRoundTrip(methodNames(), methodName, parseMethod, 3);
  expectRoundTrip(patternNames(), patternName, parsePattern, 3);
  expectRoundTrip(cellDirectionNames(), cellDirectionName, parseCellDirection, 2);
  expectRoundTrip(errorMetricNames(), errorMetricName, parseErrorMetric, 2);
  expectRoundTrip(filterChoiceNames(), filterChoiceName, parseFilterChoice, 3);
  expectRoundTrip(animationNames(), animationName, parseAnimation, 7);
  expectRoundTrip(
      weightingNames(), weightingName,
      [](std::string_view s) -> std::optional<Weighting> {
        const Result<Weighting> r = weightingFromName(s);
        return r ? std::optional<Weighting>(r.value()) : std::nullopt;
      },
      2);
  EXPECT_EQ(joinNames(methodNames()), "havran, standard, median-cut");
  EXPECT_NE(weightingFromName("nope").error().find("equal, cells"), std::string::npos);
}

TEST(PolarSize, ParsesAndNamesWxH) {
  const Result<PolarSize> s = parsePolarSize("720x180");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s.value(), (PolarSize{720, 180}));
  EXPECT_EQ(polarSizeName(s.value()), "720x180");
  EXPECT_EQ(polarSizeName(kDefaultPolar), "360x90");
  EXPECT_TRUE(parsePolarSize("16X8").ok());
  for (const char* bad : {"", "360", "0x90", "360x0", "-1x90", "360x90x", "16385x1", "axb", "360x"}) {
    const Result<PolarSize> r = parsePolarSize(bad);
    EXPECT_FALSE(r.ok()) << bad;
    if (!r.ok()) {
      EXPECT_EQ(r.code(), ErrorCode::kInvalidArgument) << bad;
      EXPECT_NE(r.error().find(std::string("'") + bad + "'"), std::string::npos) << r.error();
    }
  }
}

}  // namespace
}  // namespace ls
