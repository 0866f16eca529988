// End-to-end tests of `anatomirror run` (the whole per-frame pipeline with the image-space
// correction of paper §5): a real run on the virtual Kinect writes the video and a report whose
// figures hang together, the correction raises eta without shrinking the anatomy, the same
// input gives the same report, and inputs it cannot correct fail with one clear line.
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
using nlohmann::json;

const char* kInput = "'builtin:seed=3;motion=squat;detail=light;clothing=loose'";

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

TEST(RunCli, CorrectsTheVirtualKinectAndReportsEveryStage) {
  const fs::path dir = scratch_dir("run_builtin");
  const CommandResult r = run(std::string("run ") + kInput + " --max-frames 45 --warmup-frames 10 --scale 0.25 --detail light -q --out " +
                              (dir / "overlay.mp4").string() + " --report " + (dir / "run.json").string() +
                              " --html " + (dir / "run.html").string());
  if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << "no GL here: " << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(dir / "overlay.mp4"));
  EXPECT_GT(fs::file_size(dir / "overlay.mp4"), 1000u);
  EXPECT_FALSE(fs::exists(dir / "overlay.part.mp4"));
  ASSERT_TRUE(fs::exists(dir / "run.html"));
  const json j = read_json(dir / "run.json");
  EXPECT_EQ(j["frames"].get<int>(), 45);
  EXPECT_TRUE(j["correction"].get<bool>());
  for (const char* k : {"eta_before_mean", "eta_before_std", "eta_after_mean", "eta_after_std", "coverage_before_mean",
                        "coverage_after_mean", "area_ratio", "regions_warped_fraction"}) {
    ASSERT_TRUE(j[k].is_number()) << k;
  }
  EXPECT_GT(j["eta_after_mean"].get<double>(), j["eta_before_mean"].get<double>());
  EXPECT_GT(j["area_ratio"].get<double>(), 0.9) << "the correction shrank the anatomy";
  EXPECT_GT(j["coverage_after_mean"].get<double>(), 0.95 * j["coverage_before_mean"].get<double>());
  // The live virtual Kinect knows its true joints too.
  ASSERT_TRUE(j["truth_joint_error_px"]["after_mean"].is_number());
  EXPECT_LT(j["truth_joint_error_px"]["after_mean"].get<double>(), 20.0);
  // And measures, frame by frame, what its true anatomy at its true pose would score.
  ASSERT_TRUE(j.contains("true_anatomy_eta"));
  EXPECT_EQ(j["true_anatomy_eta"]["frames"].get<long>(), j["frames_with_body"].get<long>());
  EXPECT_GT(j["true_anatomy_eta"]["mean"].get<double>(), j["eta_before_mean"].get<double>());
  EXPECT_TRUE(j["per_frame"][30]["true_anatomy_eta"].is_number());
  {
    std::ifstream html(dir / "run.html");
    const std::string page((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
    EXPECT_NE(page.find("true anatomy at its true pose"), std::string::npos);
  }
  for (const char* region : {"head_torso", "left_arm", "right_arm", "left_leg", "right_leg"}) {
    ASSERT_TRUE(j["regions"].contains(region)) << region;
    const json& rg = j["regions"][region];
    EXPECT_TRUE(rg["eta_after_mean"].is_number()) << region;
    // The pixels off the user, consistent with η: none when η is 1, some when below.
    ASSERT_TRUE(rg["outside_px_after_mean"].is_number()) << region;
    EXPECT_GE(rg["outside_px_after_mean"].get<double>(), 0.0) << region;
    if (rg["eta_before_mean"].get<double>() < 0.999) {
      EXPECT_GT(rg["outside_px_before_mean"].get<double>(), 0.0) << region;
    }
  }
  for (const char* stage : {"track", "skin_render", "correct", "composite", "pipeline"}) {
    ASSERT_TRUE(j["ms_per_frame"][stage].is_number()) << stage;
    EXPECT_GT(j["ms_per_frame"][stage].get<double>(), 0.0) << stage;
  }
  ASSERT_EQ(j["per_frame"].size(), 45u);
  const json& f = j["per_frame"][30];
  ASSERT_EQ(f["eta_before"].size(), 5u);
  ASSERT_EQ(f["region_status"].size(), 5u);
  // The long-session record (docs/formats.md): one at the end of a take shorter than a minute.
  ASSERT_EQ(j["memory"].size(), 1u);
  const json& m = j["memory"][0];
  EXPECT_EQ(m["frame"].get<int>(), 45);
  EXPECT_GT(m["rss_mb"].get<double>(), 10.0);
  EXPECT_GE(m["peak_rss_mb"].get<double>(), m["rss_mb"].get<double>());
  // One window, the whole take (tracking is averaged over the frames with the user there,
  // over all frames in ms_per_frame).
  const double pipeline_ms = j["ms_per_frame"]["pipeline"].get<double>();
  EXPECT_NEAR(m["pipeline_ms_mean"].get<double>(), pipeline_ms, 0.01 * pipeline_ms);
  EXPECT_NEAR(m["eta_after_mean"].get<double>(), j["eta_after_mean"].get<double>(), 1e-9);
  // The tracker fixes the bone lengths: no drift, to rounding.
  EXPECT_LT(m["bone_length_max_change_mm"].get<double>(), 1e-6);
}

TEST(RunCli, AVirtualKinectRecordingIsMeasuredAgainstItsTrueJoints) {
  // A recording of the virtual Kinect brings its true joints: the report says how far the
  // anatomy's 2D skeleton is from them before and after the correction. A ground truth that
  // does not match the recording is an error naming the file.
  const fs::path dir = scratch_dir("run_truth");
  const std::string rec = (dir / "squat").string();
  const CommandResult s = run("synth --out " + rec + " --seed 5 --motion squat --detail light --clothing tight "
                              "--no-anatomy --no-silhouettes -q");
  if (s.output.find("EGL") != std::string::npos && s.exit_code != 0) GTEST_SKIP() << "no GL here: " << s.output;
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const std::string args = " --max-frames 40 --warmup-frames 10 --detail light -q --no-video --report ";
  CommandResult r = run("run " + rec + args + (dir / "run.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json j = read_json(dir / "run.json");
  ASSERT_TRUE(j.contains("truth_joint_error_px")) << j.dump().substr(0, 400);
  const json& t = j["truth_joint_error_px"];
  for (const char* k : {"before_mean", "after_mean"}) {
    ASSERT_TRUE(t[k].is_number()) << k;
    EXPECT_GT(t[k].get<double>(), 0.0) << k;  // the tracker is not the truth
    EXPECT_LT(t[k].get<double>(), 20.0) << k;  // nor 14 cm from it at 2.5 m
  }
  EXPECT_TRUE(j["regions"]["left_arm"]["truth_joint_error_px"]["after_mean"].is_number());
  EXPECT_TRUE(j["per_frame"][20]["truth_joint_error_px_after"].is_number());
  // The η of the true anatomy at the true pose, from the ground truth, beside η before: a
  // perfect tracker and calibration, above what the tracked, generic anatomy gets.
  ASSERT_TRUE(j.contains("true_anatomy_eta")) << j.dump().substr(0, 400);
  const json& te = j["true_anatomy_eta"];
  EXPECT_EQ(te["frames"].get<long>(), j["frames_with_body"].get<long>());
  EXPECT_GT(te["mean"].get<double>(), j["eta_before_mean"].get<double>());
  EXPECT_LE(te["mean"].get<double>(), 1.0);
  EXPECT_GE(te["silhouette_mean"].get<double>(), te["mean"].get<double>() - 0.005);
  EXPECT_TRUE(j["regions"]["head_torso"]["true_anatomy_eta_mean"].is_number());
  EXPECT_TRUE(j["per_frame"][20]["true_anatomy_eta"].is_number());
  // Other systems than the virtual Kinect measured: not reported (not comparable).
  r = run("run " + rec + args + (dir / "bones.json").string() + " --systems bone");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(read_json(dir / "bones.json").contains("true_anatomy_eta"));

  // A true η that is not a fraction: the run stops, naming the file and the frame.
  json gt = read_json(fs::path(rec) / "ground_truth.json");
  const json good = gt;
  gt["frames"][7]["true_anatomy_eta"]["body_index"] = 1.5;
  std::ofstream(fs::path(rec) / "ground_truth.json") << gt.dump();
  r = run("run " + rec + args + (dir / "bad.json").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("ground_truth.json: frame 7: true_anatomy_eta.body_index"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "bad.json"));

  // A recording that breaks mid-take (a depth image unreadable at frame 25): the run stops
  // there with a clear message, naming the file, and keeps the frames done (report and tracked).
  std::ofstream(fs::path(rec) / "ground_truth.json") << good.dump();
  {
    std::ofstream(fs::path(rec) / "depth" / "000025.png", std::ios::binary | std::ios::trunc) << "not a png";
    r = run("run " + rec + args + (dir / "cut.json").string() + " --tracked " + (dir / "cut_tracked.json").string());
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_NE(r.output.find("000025.png"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("keeping the 25 frames done"), std::string::npos) << r.output;
    const json cut = read_json(dir / "cut.json");
    EXPECT_EQ(cut["frames"].get<int>(), 25);
    EXPECT_TRUE(cut["interrupted"].get<bool>());
    EXPECT_NE(cut["stopped"].get<std::string>().find("000025.png"), std::string::npos);
    EXPECT_EQ(read_json(dir / "cut_tracked.json")["frames"].size(), 25u);
  }

  // The ground truth cut short: the run stops, naming it.
  gt = good;
  gt["frames"].erase(gt["frames"].size() - 1);
  std::ofstream(fs::path(rec) / "ground_truth.json") << gt.dump();
  r = run("run " + rec + args + (dir / "bad.json").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("ground_truth.json"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "bad.json"));
}

TEST(RunCli, TheTrackedSkeletonIsCausalOnARealNtuFile) {
  // Cutting the input's end changes no earlier frame's tracked joints: nothing reads ahead.
  const fs::path file = shared_data() / "ntu_skeleton" / "S001C001P002R001A008.skeleton";
  ANATOMIRROR_REQUIRE_DATA(file);
  const fs::path dir = scratch_dir("run_causal");
  const std::string args = " --no-correct --no-video --scale 0.1 --detail light -q --report " + (dir / "r.json").string();
  CommandResult r = run("run " + file.string() + args + " --tracked " + (dir / "whole.json").string());
  if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << "no GL here: " << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json whole = read_json(dir / "whole.json");
  const std::size_t n = whole["frames"].size();
  ASSERT_GT(n, 60u);
  r = run("run " + file.string() + args + " --max-frames " + std::to_string(n / 2) + " --tracked " + (dir / "half.json").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json half = read_json(dir / "half.json");
  ASSERT_EQ(half["frames"].size(), n / 2);
  int bodies = 0;
  for (std::size_t i = 0; i < n / 2; ++i) {
    ASSERT_EQ(half["frames"][i], whole["frames"][i]) << "frame " << i;
    bodies += static_cast<int>(half["frames"][i]["bodies"].size());
  }
  EXPECT_GT(bodies, 0);
  EXPECT_EQ(half["format"], "anatomirror-tracked");
  EXPECT_TRUE(half["causal"].get<bool>());
}

TEST(RunCli, RealTimeReportsLatencyAndDroppedFrames) {
  // Played at its timestamps (here twice as fast): every frame that arrives while the
  // pipeline is busy with the one before is dropped; the latency runs from arrival to image.
  const fs::path dir = scratch_dir("run_realtime");
  const CommandResult r = run("run scripted --no-correct --no-video --scale 0.25 --detail light -q --realtime --speed 2 "
                              "--max-frames 90 --report " + (dir / "r.json").string());
  if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << "no GL here: " << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json j = read_json(dir / "r.json");
  EXPECT_TRUE(j["realtime"].get<bool>());
  EXPECT_EQ(j["frames_read"].get<int>(), 90);
  EXPECT_EQ(j["frames"].get<int>() + j["dropped_frames"].get<int>(), 90);
  const json& l = j["latency_ms"];
  for (const char* k : {"p50", "p95", "max"}) ASSERT_TRUE(l[k].is_number()) << k;
  EXPECT_LE(l["p50"].get<double>(), l["p95"].get<double>());
  EXPECT_LE(l["p95"].get<double>(), l["max"].get<double>());
  EXPECT_GT(l["p50"].get<double>(), 0.0);
  EXPECT_NE(r.output.find("dropped (real time)"), std::string::npos) << r.output;
  // In real time the frames go on while the generic anatomy is generated (it takes longer than
  // a frame): some frames say so instead of waiting for it.
  int preparing = 0;
  for (const json& f : j["per_frame"]) preparing += f.value("reason", "") == "preparing the anatomy";
  EXPECT_GT(preparing, 0);
  EXPECT_TRUE(j["latency_ms_with_anatomy"]["frames"].is_number());
}

TEST(RunCli, NoCorrectMeasuresEtaAndWarpsNothing) {
  const fs::path dir = scratch_dir("run_nocorrect");
  const CommandResult r = run(std::string("run ") + kInput + " --max-frames 30 --warmup-frames 10 --scale 0.25 --detail light -q --no-video --no-correct --report " +
                              (dir / "run.json").string());
  if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << "no GL here: " << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json j = read_json(dir / "run.json");
  EXPECT_FALSE(j["correction"].get<bool>());
  EXPECT_EQ(j["regions_warped_fraction"].get<double>(), 0.0);
  EXPECT_EQ(j["eta_after_mean"].get<double>(), j["eta_before_mean"].get<double>());
}

TEST(RunCli, SameInputSameReport) {
  const fs::path dir = scratch_dir("run_determinism");
  std::string eta[2];
  for (int k = 0; k < 2; ++k) {
    const fs::path rep = dir / ("run" + std::to_string(k) + ".json");
    const CommandResult r = run(std::string("run ") + kInput + " --max-frames 30 --warmup-frames 10 --scale 0.25 --detail light -q --no-video --report " +
                                rep.string());
    if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << "no GL here: " << r.output;
    ASSERT_EQ(r.exit_code, 0) << r.output;
    json j = read_json(rep);
    // Everything but the timings.
    j.erase("ms_per_frame");
    j.erase("pipeline_fps");
    j.erase("wall_s");
    j.erase("memory");
    j.erase("latency_ms");
    j.erase("latency_ms_with_anatomy");
    j.erase("anatomy_ms");
    for (auto& f : j["per_frame"]) f.erase("ms");
    eta[k] = j.dump();
  }
  EXPECT_EQ(eta[0], eta[1]);
}

TEST(RunCli, InputsItCannotCorrectFailClearly) {
  const fs::path dir = scratch_dir("run_bad");
  {  // a skeleton-only input: no depth, no body index
    const CommandResult r = run("run scripted -q --no-video --report " + (dir / "a.json").string());
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.output.find("--no-correct"), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir / "a.json"));
  }
  {  // which runs uncorrected when told so
    const CommandResult r = run("run scripted -q --no-video --no-correct --detail light --scale 0.25 --max-frames 20 --report " +
                                (dir / "b.json").string());
    if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << "no GL here: " << r.output;
    EXPECT_EQ(r.exit_code, 0) << r.output;
  }
  {
    const CommandResult r = run(std::string("run ") + kInput + " --occlusion spheres -q --no-video");
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.output.find("--occlusion"), std::string::npos) << r.output;
  }
  {
    const CommandResult r = run(std::string("run ") + kInput + " --lambda -1 -q --no-video");
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.output.find("lambda"), std::string::npos) << r.output;
  }
  {
    const CommandResult r = run("run /nonexistent/recording -q --no-video");
    EXPECT_NE(r.exit_code, 0);
    EXPECT_NE(r.output.find("/nonexistent/recording"), std::string::npos) << r.output;
  }
}

TEST(RunCli, BatchGoesOnPastABadInput) {
  const fs::path dir = scratch_dir("run_batch");
  fs::remove_all(dir / "out");
  const CommandResult r = run(std::string("run ") + kInput + " /nonexistent/recording --out-dir " + (dir / "out").string() +
                              " --max-frames 20 --scale 0.25 --detail light -q --no-video");
  if (r.output.find("EGL") != std::string::npos && r.output.find("1 of 2 run") == std::string::npos) {
    GTEST_SKIP() << "no GL here: " << r.output;
  }
  EXPECT_EQ(r.exit_code, 1) << r.output;
  const json s = read_json(dir / "out" / "summary.json");
  EXPECT_EQ(s["ok"].get<int>(), 1);
  EXPECT_EQ(s["failed"].get<int>(), 1);
  ASSERT_EQ(s["files"].size(), 2u);
  EXPECT_EQ(s["files"][0]["status"], "ok");
  EXPECT_TRUE(fs::exists(dir / "out" / s["files"][0]["report"].get<std::string>()));
  EXPECT_EQ(s["files"][1]["status"], "failed");
  EXPECT_NE(s["files"][1]["error"].get<std::string>().find("/nonexistent/recording"), std::string::npos);
  // Several inputs without --out-dir: a usage error.
  const CommandResult two = run(std::string("run ") + kInput + " " + kInput + " -q --no-video");
  EXPECT_NE(two.exit_code, 0);
  EXPECT_NE(two.output.find("--out-dir"), std::string::npos) << two.output;
}

}  // namespace
}  // namespace anatomirror::test
