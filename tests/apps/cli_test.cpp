// End-to-end tests of the `anatomirror` program: bad input fails with one clear line naming
// the file and line or frame and a non-zero exit code, and leaves existing outputs alone;
// good input writes the documented report.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "support/cli.hpp"
#include "support/data.hpp"

namespace anatomirror::test {
namespace {

namespace fs = std::filesystem;


std::string read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// A valid one-frame, one-body NTU file: line 1 frame count, 2 body count, 3 body info,
// 4 joint count, 5..29 joints.
std::string ntu_frame_text(int joints = 25, const std::string& joint0 = "") {
  std::ostringstream s;
  s << "1\n1\n72057594037931101 0 1 1 1 1 0 0.02 0.05 2\n" << joints << "\n";
  for (int j = 0; j < joints; ++j) {
    if (j == 0 && !joint0.empty()) {
      s << joint0 << "\n";
      continue;
    }
    s << 0.01 * j << " " << 0.3 - 0.02 * j << " 3.0 250 200 1000 500 1 0 0 0 2\n";
  }
  return s.str();
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = scratch_dir("cli");
    out_ = dir_ / "tracked.json";
    report_ = dir_ / "report.json";
  }
  CommandResult track(const fs::path& input, const std::string& extra = "") {
    return run("track " + input.string() + " --out " + out_.string() + " --report " + report_.string() + " -q " + extra);
  }
  // A failure: non-zero exit, one line, naming the file (and `where` if given).
  void expect_failure(const CommandResult& r, const std::string& file, const std::string& where, const std::string& phrase) {
    EXPECT_NE(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(file), std::string::npos) << r.output;
    if (!where.empty()) {
      EXPECT_NE(r.output.find(where), std::string::npos) << r.output;
    }
    EXPECT_NE(r.output.find(phrase), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  fs::path dir_, out_, report_;
};

TEST_F(Cli, EmptyFile) {
  const fs::path f = dir_ / "empty.skeleton";
  write(f, "");
  expect_failure(track(f), "empty.skeleton", "", "empty");
}

TEST_F(Cli, TruncatedFile) {
  const std::string full = ntu_frame_text();
  const fs::path f = dir_ / "cut.skeleton";
  write(f, full.substr(0, full.size() / 2));
  expect_failure(track(f), "cut.skeleton", ":", "");
}

TEST_F(Cli, GarbageFile) {
  const fs::path f = dir_ / "garbage.skeleton";
  write(f, "\x7f" "ELF\x01\x02 not a skeleton at all\n");
  expect_failure(track(f), "garbage.skeleton", ":1:", "");
}

TEST_F(Cli, NanValue) {
  const fs::path f = dir_ / "nan.skeleton";
  write(f, ntu_frame_text(25, "nan 0.2 3.0 250 200 1000 500 1 0 0 0 2"));
  expect_failure(track(f), "nan.skeleton", ":5:", "");
}

TEST_F(Cli, WrongJointCount) {
  const fs::path f = dir_ / "joints.skeleton";
  write(f, ntu_frame_text(24));
  expect_failure(track(f), "joints.skeleton", ":4:", "24");
}

TEST_F(Cli, AbsurdValue) {
  const fs::path f = dir_ / "absurd.skeleton";
  write(f, ntu_frame_text(25, "0.1 0.2 1e6 250 200 1000 500 1 0 0 0 2"));
  expect_failure(track(f), "absurd.skeleton", ":5:", "");
}

TEST_F(Cli, UnknownFormat) {
  const fs::path f = dir_ / "notes.txt";
  write(f, "hello\n");
  expect_failure(track(f), "notes.txt", "", "unknown input format");
}

TEST_F(Cli, MissingFile) {
  expect_failure(track(dir_ / "nowhere.skeleton"), "nowhere.skeleton", "", "no such file");
}

TEST_F(Cli, TruncatedBvh) {
  const fs::path src = shared_data() / "bvh" / "02_01.bvh";
  ANATOMIRROR_REQUIRE_DATA(src);
  const std::string text = read(src);
  const fs::path f = dir_ / "cut.bvh";
  write(f, text.substr(0, text.size() - 5000));
  expect_failure(track(f), "cut.bvh", ":", "");
}

TEST_F(Cli, UnknownFilterAndBadOutputPath) {
  expect_failure(run("track scripted --filter median -q --out " + out_.string() + " --report " + report_.string()),
                 "median", "", "unknown filter");
  const CommandResult r = run("track scripted -q --out " + (dir_ / "no" / "such" / "dir.json").string() + " --report " +
                    report_.string());
  expect_failure(r, "dir.json", "", "cannot open");
}

TEST_F(Cli, FailureLeavesExistingOutputsAlone) {
  write(out_, "previous result\n");
  const fs::path f = dir_ / "bad.skeleton";
  write(f, ntu_frame_text(3));
  EXPECT_NE(track(f).exit_code, 0);
  EXPECT_EQ(read(out_), "previous result\n");
}

TEST_F(Cli, TheLiveVirtualKinectIsComparedWithItsTrueJoints) {
  // "builtin…" holds its true joints: the report compares the tracked skeleton with them.
  const CommandResult r = track("'builtin:seed=3;motion=squat;detail=light'");
  if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << "no GL here: " << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto report = nlohmann::json::parse(read(report_));
  ASSERT_TRUE(report.contains("truth")) << r.output;
  const double raw_mm = report["truth"]["raw"]["position_error_mm_mean"].get<double>();
  const double filtered_mm = report["truth"]["filtered"]["position_error_mm_mean"].get<double>();
  EXPECT_GT(raw_mm, 5.0);        // the Kinect's noise is there
  EXPECT_LT(filtered_mm, raw_mm);  // and the tracker lowers it
}

TEST_F(Cli, ReportHasTheDocumentedFields) {
  const CommandResult r = track("scripted", "--add-noise");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto report = nlohmann::json::parse(read(report_));
  for (const char* side : {"raw", "filtered"}) {
    for (const char* key : {"bone_length_cv_max", "jitter_mm_median", "limit_violations"}) {
      EXPECT_TRUE(report[side].contains(key)) << side << "." << key;
    }
  }
  for (const char* key : {"swaps_detected", "frames", "us_per_frame", "main_body", "bodies", "truth"}) {
    EXPECT_TRUE(report.contains(key)) << key;
  }
  EXPECT_LE(report["filtered"]["bone_length_cv_max"].get<double>(), 1e-6);
  EXPECT_GT(report["raw"]["bone_length_cv_max"].get<double>(), 0.02);
  EXPECT_EQ(report["filtered"]["limit_violations"].get<int>(), 0);
  EXPECT_TRUE(report["truth"]["filtered"].contains("lag_ms"));
  const auto tracked = nlohmann::json::parse(read(out_));
  EXPECT_EQ(tracked["format"], "anatomirror-tracked");
  EXPECT_EQ(tracked["frames"].size(), report["frames"].get<size_t>());
  EXPECT_EQ(tracked["frames"][0]["bodies"][0]["positions"].size(), 25u);
}

TEST_F(Cli, TwoBodiesAreReportedWithTheMainOne) {
  const fs::path f = shared_data() / "ntu_skeleton" / "S001C003P008R002A058.skeleton";
  ANATOMIRROR_REQUIRE_DATA(f);
  const CommandResult r = track(f);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto report = nlohmann::json::parse(read(report_));
  ASSERT_EQ(report["bodies"].size(), 2u);
  int mains = 0;
  for (const auto& b : report["bodies"]) mains += b["main"].get<bool>();
  EXPECT_EQ(mains, 1);
}

TEST_F(Cli, EveryReaderRunsEndToEnd) {
  for (const fs::path& f : {shared_data() / "azure_kinect_vicon" / "azure_positions.csv",
                            shared_data() / "bvh" / "131_03.bvh"}) {
    if (!fs::exists(f)) continue;
    const CommandResult r = track(f);
    EXPECT_EQ(r.exit_code, 0) << f << ": " << r.output;
  }
}

TEST(CliUsage, NoSubcommandIsAnError) {
  const CommandResult r = run("");
  EXPECT_NE(r.exit_code, 0);
}

}  // namespace
}  // namespace anatomirror::test

namespace anatomirror::test {

TEST(CliAnthropometry, PrintsTheRatiosOrFailsClearly) {
  const auto dir = shared_data() / "ansur2";
  if (std::filesystem::exists(dir)) {
    const auto r = run("anthropometry " + dir.string());
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("| upper arm | acromionradialelength | 0.191"), std::string::npos) << r.output;
  }
  const auto bad = run("anthropometry " + (scratch_dir("anthro") / "nowhere").string());
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("ANSUR_II_MALE_Public.csv: no such file or directory"), std::string::npos) << bad.output;
}

}  // namespace anatomirror::test

namespace anatomirror::test {

TEST(CliOnline, LiveModeTracksAfterTheWarmUp) {
  const auto dir = scratch_dir("online");
  const auto r = run("track scripted --online --add-noise -q --out " + (dir / "t.json").string() + " --report " +
                     (dir / "r.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(dir / "t.json");
  const auto tracked = nlohmann::json::parse(in);
  EXPECT_TRUE(tracked["frames"][0]["bodies"].empty());    // still warming up
  EXPECT_EQ(tracked["frames"][29]["bodies"].size(), 1u);  // 30th frame: tracked
  std::ifstream rin(dir / "r.json");
  const auto report = nlohmann::json::parse(rin);
  EXPECT_EQ(report["filtered"]["limit_violations"].get<int>(), 0);
  EXPECT_LE(report["filtered"]["bone_length_cv_max"].get<double>(), 1e-6);
}

}  // namespace anatomirror::test
