// Inputs the libFuzzer targets (fuzz/recording_fuzz.cpp, docs/RELIABILITY.md) found to crash or
// reach undefined behaviour, each kept as a test of the fixed reader. Run them under
// `make test-asan` too: there the undefined behaviour itself fails the test.
#include <gtest/gtest.h>

#include <string>
#include <tuple>

#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/io/recording.hpp"
#include "io/io_fixtures.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;

// manifest.json of a version-2 recording with no frames and no images, with the depth camera's
// height as recording_fuzz found it (the other keys as RecordingWriter writes them).
std::string manifest_with_depth_camera(const std::string& width, const std::string& height) {
  return R"({"format": "anatomirror-recording", "version": 2, "frame_count": 0,
  "cameras": {"depth": {"width": )" + width + R"(, "height": )" + height + R"(, "fx": 364.8, "fy": 368.0,
                        "cx": 257.7, "cy": 208.7, "R_KD": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                        "t_KD_m": [0.0, 0.0, 0.0]}},
  "joints": ["SpineBase", "SpineMid", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
             "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft", "KneeLeft", "AnkleLeft",
             "FootLeft", "HipRight", "KneeRight", "AnkleRight", "FootRight", "SpineShoulder", "HandTipLeft",
             "ThumbLeft", "HandTipRight", "ThumbRight"],
  "streams": {"bodies": "bodies.csv", "depth": null, "color": null, "body_index": null, "body_slots": null},
  "images": {}}
)";
}

// recording_fuzz found a camera side beyond int ("height": 1.08043e+13 in its mutant of a
// valid take): recording.cpp cast it unchecked (UBSan: "1.08043e+13 is outside the range of
// representable values of type 'int'"). A camera side is now checked to be 1 to 16384 px,
// the bound of the image sizes, before the cast.
TEST(FuzzRegression, CameraSizeBeyondIntIsAnError) {
  const fs::path dir = test::scratch_dir("camera");
  ASSERT_TRUE(write_recording(dir, core::BodyStream{}).ok());  // bodies.csv: the header only
  test::write_text(dir / "manifest.json", manifest_with_depth_camera("512", "424"));
  ASSERT_TRUE(open_source(dir).ok()) << open_source(dir).error().message;

  for (const auto& [width, height, bad] :
       {std::tuple{"512", "10804300000000", "height"}, std::tuple{"1e300", "424", "width"},
        std::tuple{"2147483648", "424", "width"}, std::tuple{"16385", "424", "width"},
        std::tuple{"512", "0.5", "height"}}) {
    test::write_text(dir / "manifest.json", manifest_with_depth_camera(width, height));
    const std::string what = std::string("\"cameras\".\"depth\".\"") + bad + "\" is not an image size";
    test::expect_error(open_source(dir), dir / "manifest.json", 0, what);
    test::expect_error(read_recording(dir), dir / "manifest.json", 0, what);
  }
}

// JSON nested ~30000 deep (60 KB): parse_manifest quotes a bad value in its message with
// nlohmann's dump(), which recurses once per level (AddressSanitizer: stack-overflow). Found
// probing what recording_fuzz drives; the manifest's nesting is now checked before parsing.
TEST(FuzzRegression, DeeplyNestedManifestIsAnError) {
  const fs::path dir = test::scratch_dir("deep");
  ASSERT_TRUE(write_recording(dir, core::BodyStream{}).ok());
  const std::string deep = std::string(30000, '[') + std::string(30000, ']');
  test::write_text(dir / "manifest.json", "{\"format\": " + deep + "}");
  test::expect_error(open_source(dir), dir / "manifest.json", 0, "JSON is nested too deeply (got 30001 levels");
  // Nesting inside strings does not count.
  test::write_text(dir / "manifest.json",
                   manifest_with_depth_camera("512", "424").replace(1, 0, "\"note\": \"" + deep + "\", "));
  EXPECT_TRUE(open_source(dir).ok());
}

}  // namespace
}  // namespace anatomirror::io
