// Determinism: the same input and options give bit-identical outputs run after run: the
// virtual Kinect's recording (checked in synth_cli_test), and here what `track` and `render`
// make of it: the tracked stream, the report (all but the wall-clock timing), every decoded
// video frame and the contact sheet.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "support/cli.hpp"
#include "support/data.hpp"

namespace anatomirror::test {
namespace {

namespace fs = std::filesystem;

/// The report without the fields that measure this run's wall time.
nlohmann::json without_timing(nlohmann::json r) {
  r.erase("us_per_frame");
  return r;
}

TEST(Determinism, TrackAndRenderGiveIdenticalOutputsRunAfterRun) {
  const fs::path dir = scratch_dir("determinism");
  const CommandResult s = run("synth --out " + (dir / "rec").string() +
                              " --seed 3 --motion hand_crossing --speed 4 --detail light --no-anatomy -q");
  if (s.exit_code != 0 && s.output.find("EGL") != std::string::npos) GTEST_SKIP() << s.output;
  ASSERT_EQ(s.exit_code, 0) << s.output;
  for (const char* k : {"1", "2"}) {
    const std::string d = (dir / k).string();
    fs::create_directories(d);
    const CommandResult t = run("track " + (dir / "rec").string() + " -q --out " + d + "/t.json --report " + d + "/r.json");
    ASSERT_EQ(t.exit_code, 0) << t.output;
    const CommandResult r = run("render " + (dir / "rec").string() + " --detail light --scale 0.25 -q --out " + d + "/o.mp4");
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  EXPECT_EQ(read_bytes(dir / "1" / "t.json"), read_bytes(dir / "2" / "t.json")) << "tracked stream differs";
  EXPECT_EQ(without_timing(nlohmann::json::parse(read_bytes(dir / "1" / "r.json"))),
            without_timing(nlohmann::json::parse(read_bytes(dir / "2" / "r.json"))))
      << "report differs";
  EXPECT_EQ(read_bytes(dir / "1" / "o_sheet.png"), read_bytes(dir / "2" / "o_sheet.png")) << "contact sheet differs";
  cv::VideoCapture a((dir / "1" / "o.mp4").string()), b((dir / "2" / "o.mp4").string());
  ASSERT_TRUE(a.isOpened() && b.isOpened());
  cv::Mat fa, fb;
  int frames = 0;
  while (a.read(fa)) {
    ASSERT_TRUE(b.read(fb)) << "second video is shorter";
    ASSERT_EQ(fa.size(), fb.size());
    EXPECT_EQ(cv::norm(fa, fb, cv::NORM_INF), 0.0) << "frame " << frames << " differs";
    ++frames;
  }
  EXPECT_FALSE(b.read(fb)) << "second video is longer";
  EXPECT_GT(frames, 10);
}

}  // namespace
}  // namespace anatomirror::test
