// The real-format path end to end (issue 21 part 4): `synth --format k4a` writes an Azure
// Kinect recording and the offline body tracker's JSON; tracking it gives the native recording's
// skeleton of the same seed, and `run` on it (the body index estimated from depth) corrects the
// overlay. Short: a light subject, 45 frames.

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/cli.hpp"
#include "support/data.hpp"

namespace anatomirror::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

// Median distance (mm) between the main body's joints of two tracked.json files, frame by frame.
double median_joint_distance_mm(const json& a, const json& b, int* frames_compared) {
  std::vector<double> d;
  *frames_compared = 0;
  const json& fa = a["frames"];
  const json& fb = b["frames"];
  EXPECT_EQ(fa.size(), fb.size());
  for (std::size_t k = 0; k < std::min(fa.size(), fb.size()); ++k) {
    EXPECT_EQ(fa[k]["bodies"].empty(), fb[k]["bodies"].empty()) << "frame " << k;
    if (fa[k]["bodies"].empty() || fb[k]["bodies"].empty()) continue;
    ++*frames_compared;
    const json& pa = fa[k]["bodies"][0]["positions"];
    const json& pb = fb[k]["bodies"][0]["positions"];
    for (std::size_t j = 0; j < pa.size(); ++j) {
      double s = 0;
      for (int c = 0; c < 3; ++c) {
        const double e = pa[j][c].get<double>() - pb[j][c].get<double>();
        s += e * e;
      }
      d.push_back(1000.0 * std::sqrt(s));
    }
  }
  if (d.empty()) return 1e9;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

TEST(K4aCli, TheAzureFormatTracksAsTheNativeRecordingAndTheMirrorCorrects) {
  const fs::path dir = scratch_dir("k4a");
  const std::string synth = "synth --seed 2 --motion t_pose --speed 4 --detail light --no-anatomy -q --out ";
  CommandResult r = run(synth + (dir / "k4a").string() + " --format k4a");
  if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << "no GL here: " << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"recording.mkv", "body_tracking.json", "ground_truth.json", "truth/silhouette/000000.png"}) {
    EXPECT_TRUE(fs::exists(dir / "k4a" / f)) << f;
  }
  EXPECT_FALSE(fs::exists(dir / "k4a.partial"));
  // The native skeleton of the same seed: images are not needed to compare skeletons (the
  // hidden joints come from the depth rendered while planning either way).
  r = run(synth + (dir / "native").string() + " --skeleton-only --no-silhouettes");
  ASSERT_EQ(r.exit_code, 0) << r.output;

  // The same skeleton through both formats (the JSON has no tracking states: every joint reads
  // Tracked, where the native stream marks hidden ones Inferred).
  r = run("track " + (dir / "native").string() + " -q --out " + (dir / "native.json").string() + " --report " +
          (dir / "native_report.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = run("track " + (dir / "k4a" / "recording.mkv").string() + " -q --out " + (dir / "k4a.json").string() +
          " --report " + (dir / "k4a_report.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  int frames = 0;
  const double median = median_joint_distance_mm(read_json(dir / "native.json"), read_json(dir / "k4a.json"), &frames);
  EXPECT_GT(frames, 30);
  EXPECT_LT(median, 5.0) << "median joint distance, mm";

  // The mirror on the Azure recording: its body index estimated from depth, the correction on.
  r = run("run " + (dir / "k4a" / "recording.mkv").string() + " --no-video --detail light --warmup-frames 10 -q --report " +
          (dir / "run.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json j = read_json(dir / "run.json");
  EXPECT_GT(j["frames_with_body"].get<int>(), 30);
  EXPECT_GT(j["eta_after_mean"].get<double>(), j["eta_before_mean"].get<double>());
  EXPECT_GE(j["eta_after_mean"].get<double>(), 0.98);
}

TEST(K4aCli, RejectsAnUnknownFormatAndK4aWithoutImages) {
  const fs::path dir = scratch_dir("k4a_bad");
  CommandResult r = run("synth --format avi --out " + (dir / "x").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--format 'avi': expected native or k4a"), std::string::npos) << r.output;
  r = run("synth --format k4a --skeleton-only --out " + (dir / "x").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("cannot be combined with --skeleton-only"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "x"));
}

}  // namespace
}  // namespace anatomirror::test
