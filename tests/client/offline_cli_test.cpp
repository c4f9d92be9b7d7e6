// lightstream-client on light lists (--lights-json), headless: prefix consistency, linearity
// and additivity of the linear EXR, zero lights, refused values, bad options and files. Every
// run asserts zero GL errors from --stats.
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "client/client_util.h"

namespace ls {
namespace {

namespace fs = std::filesystem;
using test::client;
using test::readPicture;
using test::readStats;
using test::tempDir;

constexpr const char* kSmall = " --width 160 --height 120";

// Renders `lights` (a file) to one linear EXR and returns it; asserts exit 0 and no GL error.
Image renderExr(const fs::path& lights, const std::string& name, const std::string& extra = "") {
  const fs::path out = tempDir() / name;
  const fs::path stats = tempDir() / (name + ".json");
  const auto r = client("--lights-json " + lights.string() + kSmall +
                        " --format exr --tonemap none --frames 1 --out " + out.string() +
                        " --stats " + stats.string() + " " + extra);
  EXPECT_EQ(r.status, 0) << r.err;
  const nlohmann::json s = readStats(stats);
  EXPECT_EQ(s.value("gl_errors", -1), 0) << s.dump();
  EXPECT_EQ(s.value("frames", 0), 1) << s.dump();
  return readPicture(out / "frame-000000.exr");
}

TEST(OfflineCli, HelpListsEveryOption) {
  const auto r = test::run("lightstream-client --help");
  EXPECT_EQ(r.status, 0);
  for (const char* opt : {"--connect", "--stream", "--client-key", "--server-key", "--lights-json",
                          "--scene", "--no-ground", "--roughness", "--exposure", "--tonemap",
                          "--view", "--lights-inset", "--shadows", "--cluster", "--no-cluster",
                          "--no-culling", "--no-glossy-sets", "--frame-ms", "--width", "--height",
                          "--vsync", "--headless", "--frames", "--out", "--format", "--stats",
                          "--timeout", "--print-stats", "--lights", "--layers", "--rate"}) {
    EXPECT_NE(r.out.find(opt), std::string::npos) << opt;
  }
}

TEST(OfflineCli, BadInputIsOneLineAndExitOne) {
  const fs::path l = test::writeLights("bad-input.json", test::spreadLights(8));
  const std::string src = " --lights-json " + l.string();
  for (const std::string& args :
       {std::string(""), " --connect tcp://127.0.0.1:1" + src, src + " --tonemap filmic",
        src + " --view sideways", src + " --format jpg", src + " --width 0", src + " --height -3",
        src + " --frame-ms -1", src + " --roughness 0", src + " --roughness 2",
        src + " --exposure nan", src + " --layers 2", src + " --rate 100", src + " --timeout 0",
        src + " --no-such-option", src + " --shadows many", src + " --print-stats",
        src + " --client-key a.key", std::string(" --lights 4 --layers 2 --connect tcp://x:1")}) {
    SCOPED_TRACE(args);
    const auto r = client(args);
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_TRUE(test::oneLine(r.err)) << r.err;
  }
}

// The budget's and the output's contract (issue 23): a count is refused with its rule (not
// "all lights" for 0 or -5), --level is a stream's, the linear EXR takes no tone map; each one
// line "lightstream-client: ...", exit 1.
TEST(OfflineCli, BudgetAndFormatRefusalsSayWhy) {
  const fs::path l = test::writeLights("budget-input.json", test::spreadLights(8));
  const std::string src = " --lights-json " + l.string();
  const std::string stream = " --connect tcp://127.0.0.1:1";
  const std::pair<std::string, const char*> refused[] = {
      {src + " --lights -5", "--lights -5: N must be >= 1 (omit --lights for all the lights)"},
      {src + " --lights 0", "--lights 0: N must be >= 1"},
      {stream + " --layers -3", "--layers -3: K must be in 0.."},
      {stream + " --level -2", "--level -2: K must be in 0.."},
      {stream + " --level 1 --weights equal", "--level takes a cell-weighted level"},
      {src + " --level 1", "need --connect"},
      {src + " --format exr --tonemap reinhard", "--tonemap reinhard does not apply"},
  };
  for (const auto& [args, says] : refused) {
    SCOPED_TRACE(args);
    const auto r = client(args + " --frames 1");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_TRUE(test::oneLine(r.err)) << r.err;
    EXPECT_EQ(r.err.rfind("lightstream-client: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(says), std::string::npos) << r.err;
  }
  const auto help = test::run("lightstream-client --help");
  EXPECT_EQ(help.status, 0);
  EXPECT_NE(help.out.find("--level"), std::string::npos) << help.out;
}

// --format exr is linear radiance: --exposure EV multiplies it by 2^EV (never ignored), and
// without --tonemap it is written linear (the stats say "none").
TEST(OfflineCli, ExposureScalesTheLinearExr) {
  const fs::path l = test::writeLights("exr-exposure.json", test::spreadLights(16, 21));
  const Image base = renderExr(l, "exr-ev0");
  const Image up = renderExr(l, "exr-ev1", "--exposure 1");
  const Image down = renderExr(l, "exr-ev-2", "--exposure -2");
  ASSERT_FALSE(base.empty());
  ASSERT_GT(test::meanValue(base), 0.0);
  Image twice = base, quarter = base;
  for (float& v : twice.rgb) v *= 2.0f;
  for (float& v : quarter.rgb) v *= 0.25f;
  EXPECT_LE(test::maxRelativeDifference(up, twice), 1e-6);
  EXPECT_LE(test::maxRelativeDifference(down, quarter), 1e-6);

  // No --tonemap with --format exr: linear, as --tonemap none
  const fs::path out = tempDir() / "exr-default-tonemap";
  const fs::path stats = tempDir() / "exr-default-tonemap.json";
  const auto r = client("--lights-json " + l.string() + kSmall + " --format exr --frames 1 --out " +
                        out.string() + " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(readStats(stats).value("tonemap", ""), "none");
  EXPECT_LE(test::maxRelativeDifference(readPicture(out / "frame-000000.exr"), base), 1e-6);
}

TEST(OfflineCli, MissingOrBrokenFilesAreOneLine) {
  const fs::path l = test::writeLights("files.json", test::spreadLights(8));
  const fs::path broken = tempDir() / "broken.obj";
  { std::ofstream(broken) << "v 0 0 0\nf 1 2 3 4 5\nthis is not an obj file\n"; }
  const fs::path notJson = tempDir() / "not.json";
  { std::ofstream(notJson) << "{\"lights\": [ {\"direction\": [0, 0, 1], \"rgb\": "; }
  const fs::path inf = tempDir() / "inf.json";
  { std::ofstream(inf) << R"({"lights": [{"direction": [0, 0, 1], "rgb": [1e39, 1, 1]}]})"; }
  const fs::path neg = tempDir() / "neg.json";
  { std::ofstream(neg) << R"({"lights": [{"direction": [0, 0, 1], "rgb": [-1, 1, 1]}]})"; }
  const fs::path badExtent = tempDir() / "bad-extent.json";
  {
    std::ofstream(badExtent)
        << R"({"lights": [{"direction": [0, 0, 1], "rgb": [1, 1, 1], "extent": -0.1}]})";
  }
  for (const std::string& args :
       {"--lights-json " + l.string() + " --scene /no/such/scene.glb",
        "--lights-json " + l.string() + " --scene " + broken.string(),
        std::string("--lights-json /no/such/lights.json"), "--lights-json " + notJson.string(),
        "--lights-json " + inf.string(), "--lights-json " + neg.string(),
        "--lights-json " + badExtent.string()}) {
    SCOPED_TRACE(args);
    const auto r = client(args + " --frames 1");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_TRUE(test::oneLine(r.err)) << r.err;
  }
}

TEST(OfflineCli, LightListsWithExtentsAreTakenWithAPrefix) {
  // Each light's optional "extent" (sample --json writes it for cell lights) is read and passed
  // on; with --lights N the prefix keeps its lights' extents. Runs clean either way.
  const LightSet all = test::spreadLights(24, 5);
  std::vector<float> extents(all.size());
  for (std::size_t i = 0; i < extents.size(); ++i) extents[i] = 0.01f * static_cast<float>(i);
  const fs::path p = tempDir() / "extents.json";
  {
    const Result<std::string> text = lightsToJson(all, nullptr, nullptr, extents);
    ASSERT_TRUE(text.ok()) << text.error();
    std::ofstream(p) << text.value();
  }
  const Image whole = renderExr(p, "extents-all");
  const Image prefix = renderExr(p, "extents-8", "--lights 8");
  EXPECT_GT(test::meanValue(whole), 0.0);
  EXPECT_GT(test::meanValue(prefix), 0.0);
}

TEST(OfflineCli, NoDisplayWithoutHeadlessIsAClearError) {
  const fs::path l = test::writeLights("nodisplay.json", test::spreadLights(8));
  // Without a display in the environment and without --headless: one line naming --headless.
  const std::string cmd = "env -u DISPLAY -u WAYLAND_DISPLAY " + std::string(LS_BIN_DIR) +
                          "/lightstream-client --lights-json " + l.string() + " --frames 1 -q";
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = ::pclose(p);
  EXPECT_EQ(WEXITSTATUS(status), 1) << out;
  EXPECT_TRUE(test::oneLine(out)) << out;
  EXPECT_NE(out.find("--headless"), std::string::npos) << out;
}

TEST(OfflineCli, ZeroLightsGiveABlackValidImage) {
  const fs::path l = test::writeLights("zero.json", LightSet{});
  const Image exr = renderExr(l, "zero-exr");
  ASSERT_EQ(exr.width, 160);
  ASSERT_EQ(exr.height, 120);
  for (float v : exr.rgb) ASSERT_EQ(v, 0.0f);
  // Tone-mapped: black too, a valid PNG of the asked size.
  const fs::path out = tempDir() / "zero-png";
  const fs::path stats = tempDir() / "zero-png.json";
  const auto r = client("--lights-json " + l.string() + kSmall + " --frames 2 --out " +
                        out.string() + " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(readStats(stats).value("gl_errors", -1), 0);
  const Image png = readPicture(out / "frame-000001.png");
  ASSERT_EQ(png.width, 160);
  EXPECT_TRUE(test::allFinite(png));
  EXPECT_LT(test::meanValue(png), 1.0 / 255.0);
}

TEST(OfflineCli, PrefixOfALightListEqualsItsRescaledFirstLights) {
  // --lights 72 on a 216-light list == the first 72 lights rescaled by 216 / 72 (shadows of the
  // first 16 lights in both).
  const LightSet all = test::spreadLights(216, 11);
  const fs::path full = test::writeLights("prefix-216.json", all);
  const fs::path first = test::writeLights("prefix-72.json", all.prefix(72));
  const Image a = renderExr(full, "prefix-a", "--lights 72");
  const Image b = renderExr(first, "prefix-b");
  ASSERT_FALSE(a.rgb.empty());
  EXPECT_GT(test::meanValue(b), 0.0);
  EXPECT_LE(test::maxRelativeDifference(a, b), 1e-5);
  // And the whole list differs from its prefix (the test can fail).
  const Image c = renderExr(full, "prefix-c");
  EXPECT_GT(test::maxRelativeDifference(c, b), 1e-3);
}

TEST(OfflineCli, LinearImageIsLinearAndAdditiveInTheLights) {
  // Every light list A, B (disjoint) and A u B: I(A u B) = I(A) + I(B), and I(2A) = 2 I(A).
  // Additivity needs shadows on every light (or none) and the glossy lobe on all lights: the
  // first S lights of A u B are not those of A.
  for (std::size_t n : {1u, 72u, 1024u}) {
    SCOPED_TRACE(n);
    const LightSet a = test::spreadLights(n, 21);
    const LightSet b = test::spreadLights(n, 22);
    LightSet ab = a, twice = a;
    for (std::size_t i = 0; i < b.size(); ++i) ab.push(b.direction[i], b.rgb[i]);
    for (glm::vec3& c : twice.rgb) c *= 2.0f;
    const std::string tag = std::to_string(n);
    const std::string flags = "--shadows 0 --no-glossy-sets --no-culling";
    const Image ia = renderExr(test::writeLights("lin-a" + tag + ".json", a), "lin-a" + tag, flags);
    const Image ib = renderExr(test::writeLights("lin-b" + tag + ".json", b), "lin-b" + tag, flags);
    const Image iab = renderExr(test::writeLights("lin-ab" + tag + ".json", ab), "lin-ab" + tag, flags);
    const Image i2 = renderExr(test::writeLights("lin-2" + tag + ".json", twice), "lin-2" + tag, flags);
    ASSERT_EQ(ia.rgb.size(), iab.rgb.size());
    Image sum = ia;
    for (std::size_t i = 0; i < sum.rgb.size(); ++i) sum.rgb[i] += ib.rgb[i];
    EXPECT_LE(test::maxRelativeDifference(iab, sum), 1e-5);
    Image doubled = ia;
    for (float& v : doubled.rgb) v *= 2.0f;
    EXPECT_LE(test::maxRelativeDifference(i2, doubled), 1e-6);
    // With shadows on every light, doubling still doubles every pixel.
    const std::string shadowed = "--shadows " + std::to_string(n);
    if (n <= 72) {
      const Image sa = renderExr(test::writeLights("lin-sa" + tag + ".json", a), "lin-sa" + tag, shadowed);
      const Image s2 = renderExr(test::writeLights("lin-s2" + tag + ".json", twice), "lin-s2" + tag, shadowed);
      Image sd = sa;
      for (float& v : sd.rgb) v *= 2.0f;
      EXPECT_LE(test::maxRelativeDifference(s2, sd), 1e-6);
    }
  }
}

TEST(OfflineCli, SequenceFileRendersEveryFrame) {
  std::vector<LightFrame> frames;
  for (std::uint64_t k = 0; k < 3; ++k) frames.push_back({k, test::spreadLights(24, static_cast<std::uint32_t>(30 + k))});
  const fs::path seq = tempDir() / "seq.json";
  ASSERT_TRUE(writeSequenceJson(seq, frames).ok());
  const fs::path out = tempDir() / "seq-out";
  const fs::path stats = tempDir() / "seq-stats.json";
  const auto r = client("--lights-json " + seq.string() + kSmall + " --out " + out.string() +
                        " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json s = readStats(stats);
  EXPECT_EQ(s.value("frames", 0), 3);
  EXPECT_EQ(s.value("gl_errors", -1), 0);
  EXPECT_EQ(s["source"], "lights-json");
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(fs::exists(out / ("frame-00000" + std::to_string(k) + ".png"))) << k;
  }
  EXPECT_FALSE(fs::exists(out / "frame-000003.png"));
}

TEST(OfflineCli, ToneMappingAdaptsToAStepWithinTheStatedTime) {
  // 30 frames at one light level, then 60 at 16x: the displayed mean jumps, then settles. The
  // adaptation's time constant is 0.5 s (ls/render/tonemap.h): 90 % of a step after 1.15 s =
  // 35 frames at the offline 30 Hz. Before the step the display is steady (< 0.5 % per frame).
  std::vector<LightFrame> frames;
  const LightSet base = test::spreadLights(72, 40);
  for (std::uint64_t k = 0; k < 90; ++k) {
    LightSet l = base;
    if (k >= 30) {
      for (glm::vec3& c : l.rgb) c *= 16.0f;
    }
    frames.push_back({k, std::move(l)});
  }
  const fs::path seq = tempDir() / "step.json";
  ASSERT_TRUE(writeSequenceJson(seq, frames).ok());
  const fs::path out = tempDir() / "step-out";
  const fs::path stats = tempDir() / "step-stats.json";
  const auto r = client("--lights-json " + seq.string() + " --width 96 --height 72 --out " +
                        out.string() + " --stats " + stats.string());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(readStats(stats).value("gl_errors", -1), 0);
  std::vector<double> mean;
  for (int k = 0; k < 90; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame-%06d.png", k);
    mean.push_back(test::meanValue(readPicture(out / name)));
  }
  for (int k = 1; k < 30; ++k) {
    EXPECT_LT(std::abs(mean[k] - mean[k - 1]) / mean[k - 1], 0.005) << k;
  }
  const double settled = mean[89], jumped = mean[30];
  EXPECT_GT(jumped, settled * 1.2);  // the step is visible before adaptation
  // Within 1.15 s (35 frames) + 2 frames of latency: within 10 % of the jump from the end.
  for (int k = 30 + 37; k < 90; ++k) {
    EXPECT_LE(std::abs(mean[k] - settled), 0.1 * (jumped - settled)) << k;
  }
  // A steady input settles back to the same exposure it had before the step (same key).
  EXPECT_NEAR(settled, mean[29], 0.05 * mean[29]);
}

}  // namespace
}  // namespace ls
