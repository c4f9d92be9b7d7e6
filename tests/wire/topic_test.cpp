#include "ls/wire/topic.h"

#include <gtest/gtest.h>

namespace ls::wire {
namespace {

TEST(Topic, NamesEndInSlash) {
  EXPECT_EQ(topicForLayer("cam0", 3), "ls1/cam0/layer/3/");
  EXPECT_EQ(topicForInfo("cam0"), "ls1/cam0/info/");
  EXPECT_EQ(topicForHeartbeat("cam0"), "ls1/cam0/hb/");
  EXPECT_EQ(topicForStats("cam0"), "ls1/cam0/stats/");
  EXPECT_EQ(topicForStream("cam0"), "ls1/cam0/");
}

TEST(Topic, LayerOnePrefixDoesNotCoverLayerTen) {
  // Prefix matching is what PUB/SUB filtering does.
  const std::string one = topicForLayer("s", 1);
  EXPECT_FALSE(topicForLayer("s", 10).starts_with(one));
  EXPECT_FALSE(topicForLayer("s", 11).starts_with(one));
  EXPECT_TRUE(topicForLayer("s", 1).starts_with(one));
  // Nor does one stream's prefix cover another whose name extends it.
  EXPECT_FALSE(topicForInfo("s1").starts_with(topicForStream("s")));
}

TEST(Topic, ParseRoundTrips) {
  for (int k : {0, 1, 9, 10, 1944}) {
    const TopicParts p = parseTopic(topicForLayer("studio-a", k));
    EXPECT_EQ(p.kind, TopicKind::kLayer);
    EXPECT_EQ(p.stream, "studio-a");
    ASSERT_TRUE(p.layer.has_value());
    EXPECT_EQ(*p.layer, k);
  }
  EXPECT_EQ(parseTopic(topicForInfo("x")).kind, TopicKind::kInfo);
  EXPECT_EQ(parseTopic(topicForHeartbeat("x")).kind, TopicKind::kHeartbeat);
  EXPECT_EQ(parseTopic(topicForStats("x")).kind, TopicKind::kStats);
}

TEST(Topic, MalformedIsOther) {
  for (const char* t : {"", "ls1/", "ls1//info/", "ls2/x/info/", "ls1/x/info", "ls1/x/layer//",
                        "ls1/x/layer/-1/", "ls1/x/layer/1a/", "ls1/x/layer/99999999999/",
                        "ls1/x/what/", "ls1/x/layer/1/2/"}) {
    const TopicParts p = parseTopic(t);
    EXPECT_EQ(p.kind, TopicKind::kOther) << t;
    EXPECT_FALSE(p.layer.has_value()) << t;
  }
}

TEST(Topic, StickyAreInfoAndLayers) {
  EXPECT_TRUE(isSticky(topicForInfo("s")));
  EXPECT_TRUE(isSticky(topicForLayer("s", 0)));
  EXPECT_FALSE(isSticky(topicForHeartbeat("s")));
  EXPECT_FALSE(isSticky(topicForStats("s")));
  EXPECT_FALSE(isSticky("other"));
}

}  // namespace
}  // namespace ls::wire
