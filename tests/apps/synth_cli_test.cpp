// End-to-end tests of `anatomirror synth` (the virtual Kinect) and of its recordings played
// through the other commands: a short session is written with its ground truth, the same seed
// gives the same files, `track` compares with the truth, `inspect` draws a frame; bad arguments
// fail with a clear message and a non-zero exit code before any work, leaving nothing behind.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>

#include "support/cli.hpp"
#include "support/data.hpp"

namespace anatomirror::test {
namespace {

namespace fs = std::filesystem;

bool no_gl(const CommandResult& r) { return r.exit_code != 0 && r.output.find("EGL") != std::string::npos; }

const std::string kShort = " --motion t_pose --speed 4 --detail light --no-anatomy -q";

TEST(SynthCli, WritesARecordingWithGroundTruthThatTrackAndInspectRead) {
  const fs::path dir = scratch_dir("synth_cli");
  const CommandResult r = run("synth --out " + (dir / "rec").string() + " --seed 5 --sex m --stature 1.80 --clothing tight" + kShort);
  if (no_gl(r)) GTEST_SKIP() << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("1.80"), std::string::npos) << r.output;
  for (const char* f : {"manifest.json", "bodies.csv", "color.mp4", "depth/000000.png", "body_index/000000.png",
                        "ground_truth.json", "truth/silhouette/000000.png"}) {
    EXPECT_TRUE(fs::exists(dir / "rec" / f)) << f;
  }
  EXPECT_FALSE(fs::exists(dir / "rec.partial"));
  const auto gt = nlohmann::json::parse(read_bytes(dir / "rec" / "ground_truth.json"));
  EXPECT_NEAR(gt["stature_m"].get<double>(), 1.80, 0.01);
  EXPECT_EQ(gt["subject"]["sex"], "m");
  EXPECT_EQ(gt["subject"]["clothing"], "tight");
  EXPECT_EQ(gt["bone_lengths"].size(), 24u);
  EXPECT_TRUE(gt["bone_lengths"].contains("ShoulderLeft-ElbowLeft"));

  // track finds the ground truth beside the recording and reports bone lengths against it.
  const CommandResult t = run("track " + (dir / "rec").string() + " -q --out " + (dir / "t.json").string() + " --report " +
                              (dir / "r.json").string() + " --html " + (dir / "r.html").string());
  ASSERT_EQ(t.exit_code, 0) << t.output;
  const auto report = nlohmann::json::parse(read_bytes(dir / "r.json"));
  ASSERT_TRUE(report.contains("truth")) << report.dump();
  EXPECT_EQ(report["truth"]["bone_lengths"].size(), 24u);
  EXPECT_GT(report["truth"]["bone_length_error_pct_mean"].get<double>(), 0.0);
  EXPECT_NE(read_bytes(dir / "r.html").find("Bone lengths: true vs estimated"), std::string::npos);

  const CommandResult i = run("inspect " + (dir / "rec").string() + " --frame 3 --out " + (dir / "f.png").string());
  ASSERT_EQ(i.exit_code, 0) << i.output;
  EXPECT_GT(fs::file_size(dir / "f.png"), 1000u);
  const CommandResult past = run("inspect " + (dir / "rec").string() + " --frame 100000 --out " + (dir / "g.png").string());
  EXPECT_NE(past.exit_code, 0);
  EXPECT_NE(past.output.find("no frame 100000"), std::string::npos) << past.output;
}

TEST(SynthCli, SameSeedSameFiles) {
  const fs::path dir = scratch_dir("synth_seed");
  for (const char* name : {"a", "b"}) {
    const CommandResult r = run("synth --out " + (dir / name).string() + " --seed 9" + kShort);
    if (no_gl(r)) GTEST_SKIP() << r.output;
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  for (const char* f : {"bodies.csv", "ground_truth.json", "depth/000004.png", "body_index/000004.png",
                        "truth/silhouette/000004.png"}) {
    EXPECT_EQ(read_bytes(dir / "a" / f), read_bytes(dir / "b" / f)) << f << " differs between two runs of seed 9";
  }
  const CommandResult c = run("synth --out " + (dir / "c").string() + " --seed 10" + kShort);
  ASSERT_EQ(c.exit_code, 0) << c.output;
  EXPECT_NE(read_bytes(dir / "a" / "bodies.csv"), read_bytes(dir / "c" / "bodies.csv"));
}

TEST(SynthCli, BadArgumentsFailClearlyBeforeAnyWork) {
  const fs::path dir = scratch_dir("synth_bad");
  std::ofstream(dir / "a_file") << "x";
  const std::string out = " --out " + (dir / "o").string();
  for (const auto& [args, why] : std::vector<std::pair<std::string, std::string>>{
           {"synth --stature 3" + out, "stature 3 m is outside"},
           {"synth --stature 1.2" + out, "1.5 <= stature <= 1.95"},
           {"synth --motion dance" + out, "unknown motion \"dance\""},
           {"synth --motion squat,bvh:" + (dir / "missing.bvh").string() + out, "missing.bvh"},
           {"synth --sex x" + out, "--sex 'x'"},
           {"synth --clothing wet" + out, "--clothing 'wet'"},
           {"synth --distance 9" + out, "distance 9"},
           {"synth --colour png" + out, "--colour 'png'"},
           {"synth --out /proc/anatomirror_rec", "cannot write"},
           {"synth --out " + (dir / "a_file" / "rec").string(), "does not exist"},
       }) {
    const CommandResult r = run(args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_NE(r.output.find(why), std::string::npos) << args << "\n" << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "o"));
  EXPECT_FALSE(fs::exists(dir / "o.partial"));
}

TEST(SynthCli, UnreadableBvhGivesTheReadersMessage) {
  const fs::path dir = scratch_dir("synth_bvh");
  std::ofstream(dir / "bad.bvh") << "HIERARCHY\nROOT Hips\n{\n";
  const CommandResult r = run("synth --out " + (dir / "o").string() + " --motion bvh:" + (dir / "bad.bvh").string() +
                              " --detail light -q");
  if (no_gl(r)) GTEST_SKIP() << r.output;
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("bad.bvh"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "o"));
}

TEST(SynthCli, RetargetsASharedBvhClip) {
  const fs::path bvh = shared_data() / "bvh";
  ANATOMIRROR_REQUIRE_DATA(bvh);
  fs::path clip;
  for (const auto& e : fs::recursive_directory_iterator(bvh)) {
    if (e.path().extension() == ".bvh") {
      clip = e.path();
      break;
    }
  }
  ASSERT_FALSE(clip.empty());
  const fs::path dir = scratch_dir("synth_bvh_real");
  const CommandResult r = run("synth --out " + (dir / "o").string() + " --motion bvh:" + clip.string() +
                              " --detail light --skeleton-only --no-anatomy --no-silhouettes -q");
  if (no_gl(r)) GTEST_SKIP() << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto gt = nlohmann::json::parse(read_bytes(dir / "o" / "ground_truth.json"));
  EXPECT_GT(gt["frames"].size(), 30u);
  EXPECT_NE(gt["motions"][0].get<std::string>().find("bvh:"), std::string::npos);
}

}  // namespace
}  // namespace anatomirror::test
