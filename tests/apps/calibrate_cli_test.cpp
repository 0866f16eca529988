// `anatomirror calibrate` end to end on virtual-Kinect recordings: the report, the model it
// writes (used by `run --user`), and the messages for what a recording lacks.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "support/cli.hpp"
#include "support/data.hpp"

namespace anatomirror {
namespace {

namespace fs = std::filesystem;
using test::CommandResult;
using test::run;
using test::scratch_dir;

nlohmann::json read_json(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

TEST(CalibrateCli, CalibratesAVirtualSubjectBetterThanItsStatureAlone) {
  const fs::path dir = scratch_dir("calibrate_subject");
  const std::string rec = (dir / "rec").string();
  const CommandResult s = run("synth --out " + rec + " --seed 204 --sex m --stature 1.66 --clothing tight "
                              "--motion calibration --detail light --no-anatomy -q");
  if (s.exit_code != 0 && s.output.find("EGL") != std::string::npos) GTEST_SKIP() << s.output;
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const std::string glb = (dir / "user.glb").string(), report = (dir / "calib.json").string();
  const CommandResult c = run("calibrate " + rec + " --out " + glb + " --report " + report + " --html " +
                              (dir / "calib.html").string() + " --sex m --clothing tight --detail light -q");
  ASSERT_EQ(c.exit_code, 0) << c.output;
  EXPECT_NE(c.output.find("against the ground truth"), std::string::npos) << c.output;
  const nlohmann::json r = read_json(report);
  EXPECT_EQ(r["format"], "anatomirror-calibration");
  ASSERT_EQ(r["bone_lengths"].size(), 24u);
  for (const auto& [name, length] : r["bone_lengths"].items()) {
    EXPECT_GT(length.get<double>(), 0.02) << name;
    EXPECT_LT(length.get<double>(), 0.6) << name;
  }
  for (const char* k : {"stature_m", "shoulder_width_m", "hip_width_m", "residuals", "stage_s", "widths", "poses",
                        "key_points", "bone_length_error_pct_mean", "bone_length_error_pct_max", "stature_error_pct",
                        "shoulder_width_error_pct", "hip_width_error_pct"}) {
    EXPECT_TRUE(r.contains(k)) << k;
  }
  EXPECT_EQ(r["key_points"].size(), 10u);  // the waist, the hips and the 8 limb links
  EXPECT_TRUE(r["poses"]["missing"].empty());
  // Measured for this subject (docs/BENCHMARKS.md, "Calibration"): the stature within 1 %, and
  // the bones nearer the truth than the template scaled to that stature.
  EXPECT_LT(r["stature_error_pct"].get<double>(), 1.0);
  EXPECT_LT(r["bone_length_error_pct_mean"].get<double>(),
            r["baselines"]["stature_only"]["bone_length_error_pct_mean"].get<double>());
  EXPECT_LT(r["bone_length_error_pct_mean"].get<double>(),
            r["baselines"]["stream_median"]["bone_length_error_pct_mean"].get<double>());
  EXPECT_TRUE(fs::exists(dir / "calib_silhouette.png"));
  EXPECT_TRUE(fs::exists(dir / "calib_stages.png"));
  // The fit of the silhouette improves from the template to the result (0.761 → 0.837 measured).
  ASSERT_EQ(r["silhouette_fit"].size(), 4u);  // template, skeleton, girth and forearms, skin registered
  EXPECT_GT(r["silhouette_fit"][2]["silhouette_iou"].get<double>(), r["silhouette_fit"][0]["silhouette_iou"].get<double>());
  EXPECT_GT(r["silhouette_fit"][3]["silhouette_iou"].get<double>(), r["silhouette_fit"][2]["silhouette_iou"].get<double>() - 0.01);
  // The skin registration (paper 2.2): the pose, then the key points and the cloud, each energy's residual falling.
  const auto& sr = r["skin_registration"];
  ASSERT_EQ(sr["stages"].size(), 4u);
  EXPECT_LT(sr["stages"][3]["cloudpoint_rms_mm"].get<double>(), 0.5 * sr["stages"][0]["cloudpoint_rms_mm"].get<double>());
  EXPECT_LT(sr["stages"][3]["keypoint_rms_mm"].get<double>(), sr["stages"][0]["keypoint_rms_mm"].get<double>());
  EXPECT_GT(sr["stages"][3]["cloud_pairs"].get<int>(), 200);
  EXPECT_TRUE(r["residuals"].contains("cloudpoint_rms_mm"));
  EXPECT_GT(r["silhouette_fit"][0]["silhouette_iou"].get<double>(), 0.5);
  EXPECT_LT(r["bone_check"]["joint_gap_mm_mean"].get<double>(), 10.0);
  EXPECT_FALSE(fs::exists(dir / "user.part.glb"));
  // The model is the user's anatomy for the other commands.
  const CommandResult info = run("model info " + glb);
  ASSERT_EQ(info.exit_code, 0) << info.output;
  const CommandResult mirror = run("run " + rec + " --user " + glb + " --max-frames 8 --no-video -q --report " +
                                   (dir / "run.json").string());
  ASSERT_EQ(mirror.exit_code, 0) << mirror.output;
  if (std::system("command -v xvfb-run > /dev/null 2>&1") == 0) {
    const CommandResult v = test::run_shell("xvfb-run -a -s '-screen 0 1280x800x24' " + std::string(ANATOMIRROR_BINARY) +
                                            " view " + rec + " --user " + glb + " --width 480 --height 270 --frames 2 "
                                            "--screenshot " + (dir / "view.png").string());
    ASSERT_EQ(v.exit_code, 0) << v.output;
    EXPECT_TRUE(fs::exists(dir / "view.png"));
  }
}

TEST(CalibrateCli, TheLiveVirtualKinectIsComparedWithItsTruth) {
  // `builtin…` played live has its truth in memory: the same comparison as a recording's
  // ground_truth.json and truth/subject.glb give (bone lengths, the limbs' radii, the torso).
  const fs::path dir = scratch_dir("calibrate_live");
  const std::string report = (dir / "calib.json").string();
  const CommandResult c = run("calibrate 'builtin:seed=3;motion=calibration;detail=light' --out " +
                              (dir / "user.glb").string() + " --report " + report + " --detail light -q");
  if (c.exit_code != 0 && c.output.find("EGL") != std::string::npos) GTEST_SKIP() << c.output;
  ASSERT_EQ(c.exit_code, 0) << c.output;
  EXPECT_NE(c.output.find("against the ground truth"), std::string::npos) << c.output;
  const nlohmann::json r = read_json(report);
  ASSERT_TRUE(r.contains("truth")) << r.dump().substr(0, 300);
  EXPECT_LT(r["truth"]["bone_length_error_pct_mean"].get<double>(), 15.0);
  EXPECT_TRUE(r["baselines"]["stature_only"]["bone_length_error_pct_mean"].is_number());
  ASSERT_TRUE(r["limb_radius_error_pct_after"].is_number());
  EXPECT_GT(r["limbs"]["upper_arm"]["true_radius_m"].get<double>(), 0.01);
  EXPECT_TRUE(r["torso_breadth_error_pct_after"].is_number());
}

TEST(CalibrateCli, SaysWhatTheRecordingLacks) {
  const fs::path dir = scratch_dir("calibrate_lacks");
  // Only a T-pose, skeleton only.
  const std::string tpose = (dir / "tpose").string();
  const CommandResult s = run("synth --out " + tpose + " --motion t_pose --skeleton-only --no-anatomy -q");
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const std::string out = " --out " + (dir / "u.glb").string() + " --report " + (dir / "c.json").string() + " -q";
  const CommandResult poses = run("calibrate " + tpose + out);
  EXPECT_EQ(poses.exit_code, 1);
  EXPECT_NE(poses.output.find("no elbow flexion was found"), std::string::npos) << poses.output;
  EXPECT_NE(poses.output.find("no left knee flexion was found"), std::string::npos) << poses.output;
  const CommandResult depth = run("calibrate " + tpose + out + " --allow-missing-poses");
  EXPECT_EQ(depth.exit_code, 1);
  EXPECT_NE(depth.output.find("no depth images"), std::string::npos) << depth.output;
  EXPECT_FALSE(fs::exists(dir / "u.glb"));
  EXPECT_FALSE(fs::exists(dir / "c.json"));

  // The user 1 m from the sensor: head and feet out of the image.
  const std::string close = (dir / "close").string();
  const CommandResult s2 = run("synth --out " + close + " --motion t_pose --distance 1.0 --detail light --no-anatomy -q");
  if (s2.exit_code != 0 && s2.output.find("EGL") != std::string::npos) GTEST_SKIP() << s2.output;
  ASSERT_EQ(s2.exit_code, 0) << s2.output;
  const CommandResult cut = run("calibrate " + close + out + " --allow-missing-poses");
  EXPECT_EQ(cut.exit_code, 1);
  EXPECT_NE(cut.output.find("half out of view"), std::string::npos) << cut.output;

  for (const auto& [args, expected] : std::vector<std::pair<std::string, std::string>>{
           {tpose + " --out " + (dir / "u.obj").string(), "expected a .glb"},
           {tpose + " --clothing wetsuit" + out, "--clothing 'wetsuit'"},
           {tpose + " --sex x" + out, "--sex 'x'"},
           {tpose + " --fit-limbs elbow" + out, "unknown limb 'elbow'"},
           {(dir / "missing").string() + out, "missing"},
           {tpose + " --out /nonexistent-dir/u.glb", "does not exist"}}) {
    const CommandResult r = run("calibrate " + args);
    EXPECT_EQ(r.exit_code, 1) << args;
    EXPECT_NE(r.output.find(expected), std::string::npos) << args << "\n" << r.output;
  }
}

}  // namespace
}  // namespace anatomirror
