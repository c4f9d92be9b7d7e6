// The libcamera source on a machine without cameras: a clear one-line error, quickly, and
// again on a second try (the camera manager is made and freed cleanly).
#include <chrono>
#include <string>

#include <gtest/gtest.h>

#include "../../server/capture/src/sources.h"

namespace ls::capture {
namespace {

#if defined(LS_HAVE_LIBCAMERA)
TEST(LibcameraSource, NoCameraIsAClearErrorNeverAHang) {
  for (const std::string id : {"", "no-such-camera"}) {
    const auto t0 = std::chrono::steady_clock::now();
    auto source = makeLibcameraSource(id, SourceOptions{});
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(seconds, 10.0);
    if (source) GTEST_SKIP() << "this machine has a camera: " << source.value()->describe();
    EXPECT_NE(source.error().find("libcamera"), std::string::npos) << source.error();
    EXPECT_TRUE(source.error().find("no camera found (0 cameras enumerated)") != std::string::npos ||
                source.error().find("camera manager failed to start") != std::string::npos)
        << source.error();
    EXPECT_EQ(source.error().find('\n'), std::string::npos) << "one line";
  }
}
#else
TEST(LibcameraSource, NotBuilt) { GTEST_SKIP() << "built without libcamera"; }
#endif

}  // namespace
}  // namespace ls::capture
