// End-to-end tests of `anatomirror render`, `view` and `model`: real runs on the built-in motion,
// an NTU file and a BVH clip (outputs exist and look like video and PNG), and bad arguments or
// files fail with one clear line and a non-zero exit code, leaving nothing half-written.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <utility>

#include "support/cli.hpp"
#include "support/data.hpp"

namespace anatomirror::test {
namespace {

namespace fs = std::filesystem;


bool starts_with_bytes(const fs::path& p, std::size_t offset, const std::string& magic) {
  std::ifstream in(p, std::ios::binary);
  std::string buf(offset + magic.size(), '\0');
  in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
  return in && buf.substr(offset) == magic;
}

TEST(RenderCli, BuiltinWritesVideoAndContactSheet) {
  const fs::path dir = scratch_dir("render_builtin");
  const CommandResult r = run("render builtin:detail=light --max-frames 12 --warmup-frames 5 --scale 0.25 --detail light -q --out " +
                              (dir / "overlay.mp4").string());
  if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << "no GL here: " << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Frames 0 and 1 have nobody in view; the skeleton is measured from frames 2..6 (causal).
  EXPECT_NE(r.output.find("12 frames (6 with the tracked body)"), std::string::npos) << r.output;
  ASSERT_TRUE(fs::exists(dir / "overlay.mp4"));
  EXPECT_GT(fs::file_size(dir / "overlay.mp4"), 1000u);
  EXPECT_TRUE(starts_with_bytes(dir / "overlay.mp4", 4, "ftyp")) << "not an MP4";
  ASSERT_TRUE(fs::exists(dir / "overlay_sheet.png"));
  EXPECT_TRUE(starts_with_bytes(dir / "overlay_sheet.png", 1, "PNG"));
  EXPECT_FALSE(fs::exists(dir / "overlay.part.mp4")) << "temporary left behind";
}

TEST(RenderCli, NtuAndBvhRender) {
  const fs::path ntu = shared_data() / "ntu_skeleton";
  const fs::path bvh = shared_data() / "bvh";
  ANATOMIRROR_REQUIRE_DATA(ntu);
  ANATOMIRROR_REQUIRE_DATA(bvh);
  fs::path ntu_file, bvh_file;
  for (const auto& e : fs::recursive_directory_iterator(ntu)) {
    if (e.path().extension() == ".skeleton") { ntu_file = e.path(); break; }
  }
  for (const auto& e : fs::recursive_directory_iterator(bvh)) {
    if (e.path().extension() == ".bvh") { bvh_file = e.path(); break; }
  }
  ASSERT_FALSE(ntu_file.empty());
  ASSERT_FALSE(bvh_file.empty());
  const fs::path dir = scratch_dir("render_real");
  for (const auto& [in, name] : {std::pair{ntu_file, "ntu.mp4"}, std::pair{bvh_file, "bvh.mp4"}}) {
    const CommandResult r = run("render " + in.string() + " --max-frames 8 --warmup-frames 4 --scale 0.25 --detail light -q --out " +
                                (dir / name).string());
    if (r.output.find("EGL") != std::string::npos && r.exit_code != 0) GTEST_SKIP() << r.output;
    ASSERT_EQ(r.exit_code, 0) << in << ": " << r.output;
    EXPECT_TRUE(fs::exists(dir / name)) << in;
  }
}

TEST(RenderCli, BadArgumentsFailClearly) {
  const fs::path dir = scratch_dir("render_bad");
  const std::string out = " --out " + (dir / "o.mp4").string();
  struct Case { std::string args, message; };
  for (const Case& c : std::vector<Case>{
           {"render builtin --systems bone,liver" + out, "unknown system 'liver'"},
           {"render builtin --opacity 1.5" + out, "--opacity"},
           {"render builtin --scale 3" + out, "--scale"},
           {"render builtin --sex x" + out, "--sex 'x'"},
           {"render builtin --skinning quad" + out, "--skinning 'quad'"},
           {"render builtin --out " + (dir / "o.avi").string(), "expected a .mp4"},
           {"render builtin --out /nonexistent-dir/o.mp4", "does not exist"},
           {"render " + (dir / "missing.skeleton").string() + out, "missing.skeleton"},
           {"render builtin --model " + (dir / "missing.glb").string() + out, "missing.glb"},
       }) {
    const CommandResult r = run(c.args);
    EXPECT_NE(r.exit_code, 0) << c.args;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(r.output.find("terminate"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "o.mp4"));
}

TEST(RenderCli, CorruptModelFileFails) {
  const fs::path dir = scratch_dir("render_corrupt_model");
  std::ofstream(dir / "bad.glb", std::ios::binary) << "glTF\x02\x00\x00\x00garbage";
  const CommandResult r = run("render builtin --max-frames 20 -q --model " + (dir / "bad.glb").string() + " --out " +
                              (dir / "o.mp4").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("bad.glb"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "o.mp4"));
}

TEST(ModelCli, GenerateInfoAndBadArguments) {
  const fs::path dir = scratch_dir("model_cli");
  const fs::path glb = dir / "f162.glb";
  CommandResult r = run("model generate --sex f --stature 1.62 --detail light --out " + glb.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(glb));
  EXPECT_TRUE(starts_with_bytes(glb, 0, "glTF"));
  r = run("model info " + glb.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("right femur"), std::string::npos) << r.output;
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"model generate --stature 3 --out " + (dir / "x.glb").string(), "stature_m = 3"},
           {"model generate --sex x --out " + (dir / "x.glb").string(), "--sex 'x'"},
           {"model generate --detail ultra --out " + (dir / "x.glb").string(), "ultra"},
           {"model info " + (dir / "nothing.glb").string(), "nothing.glb"},
       }) {
    r = run(args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_NE(r.output.find(message), std::string::npos) << args << "\n" << r.output;
  }
  EXPECT_FALSE(fs::exists(dir / "x.glb"));
}

TEST(ViewCli, NoDisplayIsAClearError) {
  // Without $DISPLAY the window cannot open: one line, exit 1, no crash.
  const CommandResult r = run("view generic --detail light --screenshot /tmp/x.png < /dev/null");
  if (std::getenv("DISPLAY")) GTEST_SKIP() << "a display is present";
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("anatomirror view: error:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("xvfb-run"), std::string::npos) << r.output;
}

TEST(ViewCli, ScreenshotUnderXvfb) {
  if (std::system("command -v xvfb-run > /dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed";
  const fs::path dir = scratch_dir("view_shot");
  const CommandResult r = run_shell("xvfb-run -a -s '-screen 0 1280x800x24' " + std::string(ANATOMIRROR_BINARY) +
                                    " view scripted --detail light --width 640 --height 400 --frames 3 --screenshot " +
                                    (dir / "view.png").string());
  const std::string& output = r.output;
  ASSERT_EQ(r.exit_code, 0) << output;
  ASSERT_TRUE(fs::exists(dir / "view.png")) << output;
  EXPECT_TRUE(starts_with_bytes(dir / "view.png", 1, "PNG"));
}

/// The η pair of the "mirror: …, eta B -> A, …" line `view --screenshot` prints; NaNs if absent.
std::pair<double, double> mirror_eta(const std::string& output) {
  const auto at = output.find("eta ", output.find("mirror: frame"));
  double before = NAN, after = NAN;
  if (at == std::string::npos || std::sscanf(output.c_str() + at, "eta %lf -> %lf", &before, &after) != 2) {
    return {NAN, NAN};
  }
  return {before, after};
}

TEST(ViewCli, MirrorShowsTheCorrectedOverlayAndItsEta) {
  // An input with images plays as the mirror: the whole per-frame pipeline of `run`, the
  // correction switched on by default and off by --no-correct, η in the heads-up display.
  if (std::system("command -v xvfb-run > /dev/null 2>&1") != 0) GTEST_SKIP() << "xvfb-run not installed";
  const fs::path dir = scratch_dir("view_mirror");
  const std::string input = "'builtin:seed=3;motion=squat;detail=light;clothing=loose'";
  auto view = [&](const std::string& extra, const fs::path& png) {
    return run_shell("xvfb-run -a -s '-screen 0 1280x800x24' " + std::string(ANATOMIRROR_BINARY) + " view " + input +
                     " --detail light --width 640 --height 360 --frames 14 --warmup-frames 8 --screenshot " + png.string() + extra);
  };
  const CommandResult on = view("", dir / "on.png");
  ASSERT_EQ(on.exit_code, 0) << on.output;
  ASSERT_TRUE(starts_with_bytes(dir / "on.png", 1, "PNG"));
  EXPECT_NE(on.output.find("correction on"), std::string::npos) << on.output;
  const auto [on_before, on_after] = mirror_eta(on.output);
  EXPECT_GT(on_before, 0.5) << on.output;
  EXPECT_LE(on_before, 1.0) << on.output;
  EXPECT_GE(on_after, on_before - 0.01) << on.output;

  const CommandResult off = view(" --no-correct", dir / "off.png");
  ASSERT_EQ(off.exit_code, 0) << off.output;
  EXPECT_NE(off.output.find("correction off"), std::string::npos) << off.output;
  const auto [off_before, off_after] = mirror_eta(off.output);
  EXPECT_EQ(off_before, off_after) << off.output;  // measured, nothing warped
  EXPECT_NEAR(off_before, on_before, 1e-9) << "the same frame before correction";
}

}  // namespace
}  // namespace anatomirror::test
