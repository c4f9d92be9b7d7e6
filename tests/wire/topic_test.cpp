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
  EXPECT_EQ(topicForBackdrop("x"), "ls1/x/backdrop/");
  EXPECT_EQ(parseTopic(topicForBackdrop("x")).kind, TopicKind::kBackdrop);
  EXPECT_EQ(parseTopic(topicForBackdrop("x")).stream, "x");
  EXPECT_TRUE(isSticky(topicForBackdrop("x")));  // a late joiner gets the latest image
  EXPECT_EQ(parseTopic("ls1/x/backdrop/0/").kind, TopicKind::kOther);
  EXPECT_TRUE(subscriptionCanMatch(topicForBackdrop("s"), "s"));
  EXPECT_TRUE(subscriptionCanMatch("ls1/s/back", "s"));
  EXPECT_FALSE(subscriptionCanMatch("ls1/s/backdrop/x", "s"));
  EXPECT_TRUE(subscriptionCanMatchAny(topicForBackdrop("any.stream")));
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

TEST(Topic, LevelTopicsCoverExactlyTheirLevel) {
  EXPECT_EQ(topicForLevel("cam0", 2), "ls1/cam0/level/2/");
  const std::string one = topicForLevel("s", 1);
  for (const std::string& t : {topicForLevel("s", 10), topicForLevel("s", 11), topicForLevel("s", 0),
                               topicForLayer("s", 1), topicForLayer("s", 10), topicForInfo("s")})
    EXPECT_FALSE(t.starts_with(one)) << t;
  EXPECT_FALSE(topicForLevel("s", 1).starts_with(topicForLayer("s", 1)));
  for (int k : {0, 1, 9, 10, 1944}) {
    const TopicParts p = parseTopic(topicForLevel("studio-a", k));
    EXPECT_EQ(p.kind, TopicKind::kLevel);
    EXPECT_EQ(p.stream, "studio-a");
    EXPECT_FALSE(p.layer.has_value());
    ASSERT_TRUE(p.level.has_value());
    EXPECT_EQ(*p.level, k);
  }
  for (const char* t : {"ls1/x/level//", "ls1/x/level/-1/", "ls1/x/level/1a/", "ls1/x/levels/1/",
                        "ls1/x/level/1/2/", "ls1/x/level/99999999999/"}) {
    const TopicParts p = parseTopic(t);
    EXPECT_EQ(p.kind, TopicKind::kOther) << t;
    EXPECT_FALSE(p.level.has_value()) << t;
  }
  // A publisher admits level subscriptions as it does layer ones, and nothing else
  EXPECT_TRUE(subscriptionCanMatch(topicForLevel("s", 12), "s"));
  EXPECT_TRUE(subscriptionCanMatch("ls1/s/lev", "s"));
  EXPECT_FALSE(subscriptionCanMatch("ls1/s/level/1x", "s"));
  EXPECT_FALSE(subscriptionCanMatch("ls1/s/level/123/", "s"));
  EXPECT_TRUE(subscriptionCanMatchAny(topicForLevel("any.stream", 3)));
}

TEST(Topic, StickyAreInfoLayersAndLevels) {
  EXPECT_TRUE(isSticky(topicForInfo("s")));
  EXPECT_TRUE(isSticky(topicForLayer("s", 0)));
  EXPECT_TRUE(isSticky(topicForLevel("s", 3)));
  EXPECT_FALSE(isSticky(topicForHeartbeat("s")));
  EXPECT_FALSE(isSticky(topicForStats("s")));
  EXPECT_FALSE(isSticky("other"));
}

}  // namespace
}  // namespace ls::wire
