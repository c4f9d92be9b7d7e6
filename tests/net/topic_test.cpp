#include "ls/net/topic.h"

#include <gtest/gtest.h>

namespace ls::net {
namespace {

TEST(Topic, NamesEndInSlash) {
  EXPECT_EQ(layerTopic("cam0", 3), "ls1/cam0/layer/3/");
  EXPECT_EQ(infoTopic("cam0"), "ls1/cam0/info/");
  EXPECT_EQ(heartbeatTopic("cam0"), "ls1/cam0/hb/");
  EXPECT_EQ(statsTopic("cam0"), "ls1/cam0/stats/");
  EXPECT_EQ(streamPrefix("cam0"), "ls1/cam0/");
}

TEST(Topic, LayerOnePrefixDoesNotCoverLayerTen) {
  // Prefix matching is what PUB/SUB filtering does.
  const std::string one = layerTopic("s", 1);
  EXPECT_FALSE(layerTopic("s", 10).starts_with(one));
  EXPECT_FALSE(layerTopic("s", 11).starts_with(one));
  EXPECT_TRUE(layerTopic("s", 1).starts_with(one));
  // Nor does one stream's prefix cover another whose name extends it.
  EXPECT_FALSE(infoTopic("s1").starts_with(streamPrefix("s")));
}

TEST(Topic, ParseRoundTrips) {
  for (int k : {0, 1, 9, 10, 1944}) {
    const TopicParts p = parseTopic(layerTopic("studio-a", k));
    EXPECT_EQ(p.kind, TopicKind::kLayer);
    EXPECT_EQ(p.stream, "studio-a");
    ASSERT_TRUE(p.layer.has_value());
    EXPECT_EQ(*p.layer, k);
  }
  EXPECT_EQ(parseTopic(infoTopic("x")).kind, TopicKind::kInfo);
  EXPECT_EQ(parseTopic(heartbeatTopic("x")).kind, TopicKind::kHeartbeat);
  EXPECT_EQ(parseTopic(statsTopic("x")).kind, TopicKind::kStats);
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
  EXPECT_TRUE(isSticky(infoTopic("s")));
  EXPECT_TRUE(isSticky(layerTopic("s", 0)));
  EXPECT_FALSE(isSticky(heartbeatTopic("s")));
  EXPECT_FALSE(isSticky(statsTopic("s")));
  EXPECT_FALSE(isSticky("other"));
}

}  // namespace
}  // namespace ls::net
