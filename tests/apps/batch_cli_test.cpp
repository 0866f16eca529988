// End-to-end tests of `anatomirror track --out-dir` (batch mode: several inputs or folders of
// them, one output pair each, a summary, past bad files) and of Ctrl-C on the long commands
// (render and synth stop at the next frame, keep or remove what they must, exit 130):
// docs/RELIABILITY.md, "Batch mode" and "Interrupts".
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <fcntl.h>
#include <fstream>
#include <iterator>
#include <sstream>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "support/cli.hpp"
#include "support/data.hpp"

extern char** environ;

namespace anatomirror::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

bool no_gl(const std::string& output, int exit_code) {
  return exit_code != 0 && output.find("EGL") != std::string::npos;
}

// An NTU RGB+D .skeleton text of one person standing and swaying, `frames` frames: enough for
// the tracker to estimate a skeleton. Joints in SDK order, camera space (m), all Tracked.
std::string ntu_standing(int frames, double sway_m) {
  // x toward a facing person's right (so the left joints have x < 0), y up, z away.
  const double joints[25][3] = {
      {0, 0, 0},          {0, 0.30, 0},        {0, 0.58, 0},        {0, 0.72, 0},         // spine, neck, head
      {-0.18, 0.50, 0},   {-0.20, 0.22, 0},    {-0.21, -0.02, 0},   {-0.21, -0.10, 0},    // left arm
      {0.18, 0.50, 0},    {0.20, 0.22, 0},     {0.21, -0.02, 0},    {0.21, -0.10, 0},     // right arm
      {-0.08, -0.02, 0},  {-0.09, -0.44, 0},   {-0.09, -0.84, 0},   {-0.09, -0.90, -0.1}, // left leg
      {0.08, -0.02, 0},   {0.09, -0.44, 0},    {0.09, -0.84, 0},    {0.09, -0.90, -0.1},  // right leg
      {0, 0.50, 0},       {-0.21, -0.18, 0},   {-0.19, -0.12, -0.04}, {0.21, -0.18, 0},  {0.19, -0.12, -0.04}};
  std::ostringstream s;
  s << frames << "\n";
  for (int f = 0; f < frames; ++f) {
    s << "1\n72057594037931101 0 1 1 1 1 0 0.02 0.05 2\n25\n";
    const double dx = sway_m * std::sin(0.1 * f);
    for (int j = 0; j < 25; ++j) {
      const double wobble = 0.002 * std::sin(1.7 * f + j);  // a little measurement noise
      s << joints[j][0] + dx + wobble << " " << joints[j][1] + 0.1 << " " << joints[j][2] + 2.5 - wobble
        << " 250 200 1000 500 1 0 0 0 2\n";
    }
  }
  return s.str();
}

class BatchCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = scratch_dir("batch");
    in_ = dir_ / "in";
    out_ = dir_ / "out";
    fs::create_directories(in_);
  }
  fs::path dir_, in_, out_;
};

// The acceptance case: a folder with two good files and a corrupt one between them
// (sorted by name) gives the two outputs, the error in the summary and exit code 1; files
// that are not inputs are left alone.
TEST_F(BatchCli, FolderWithTwoGoodFilesAndACorruptOne) {
  write(in_ / "a_good.skeleton", ntu_standing(60, 0.03));
  write(in_ / "b_corrupt.skeleton", "3\n1\n72057594037931101 0 1 1 1 1 0 0.02 0.05 2\n25\n0.1 0.2\n");
  write(in_ / "c_good.skeleton", ntu_standing(45, 0.05));
  write(in_ / "notes.txt", "not an input\n");
  const CommandResult r = run("track " + in_.string() + " --out-dir " + out_.string() + " -q");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  for (const char* name : {"a_good", "c_good"}) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(fs::exists(out_ / (std::string(name) + ".tracked.json")));
    ASSERT_TRUE(fs::exists(out_ / (std::string(name) + ".report.json")));
    const json tracked = json::parse(read_bytes(out_ / (std::string(name) + ".tracked.json")));
    EXPECT_EQ(tracked["format"], "anatomirror-tracked");
    const json report = json::parse(read_bytes(out_ / (std::string(name) + ".report.json")));
    EXPECT_EQ(report["frames"].get<int>(), name[0] == 'a' ? 60 : 45);
    EXPECT_LE(report["filtered"]["bone_length_cv_max"].get<double>(), 1e-6);
  }
  EXPECT_FALSE(fs::exists(out_ / "b_corrupt.tracked.json"));
  EXPECT_FALSE(fs::exists(out_ / "b_corrupt.report.json"));
  EXPECT_FALSE(fs::exists(out_ / "notes.tracked.json"));

  const json summary = json::parse(read_bytes(out_ / "summary.json"));
  EXPECT_EQ(summary["format"], "anatomirror-track-batch");
  EXPECT_EQ(summary["ok"].get<int>(), 2);
  EXPECT_EQ(summary["failed"].get<int>(), 1);
  EXPECT_FALSE(summary["interrupted"].get<bool>());
  ASSERT_EQ(summary["files"].size(), 3u);
  const json& bad = summary["files"][1];
  EXPECT_EQ(bad["name"], "b_corrupt");
  EXPECT_EQ(bad["status"], "failed");
  EXPECT_NE(bad["error"].get<std::string>().find("b_corrupt.skeleton"), std::string::npos) << bad.dump();
  EXPECT_EQ(summary["files"][0]["status"], "ok");
  EXPECT_EQ(summary["files"][0]["frames"].get<int>(), 60);
  EXPECT_EQ(summary["files"][0]["tracked"], "a_good.tracked.json");
  EXPECT_EQ(summary["files"][2]["status"], "ok");

  // The table: a header, a row per file (the error in the bad one's), the tally.
  EXPECT_NE(r.output.find("file"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("status"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("error: " + (in_ / "b_corrupt.skeleton").string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("2 of 3 tracked, 1 failed"), std::string::npos) << r.output;
}

// All good: exit 0. Inputs may be listed one by one (and mixed with folders and the built-in
// 'scripted' motion); equal names get the whole file name, then a counter.
TEST_F(BatchCli, ExplicitInputsAndNameCollisions) {
  fs::create_directories(in_ / "one");
  fs::create_directories(in_ / "two");
  write(in_ / "one" / "take.skeleton", ntu_standing(40, 0.03));
  write(in_ / "two" / "take.skeleton", ntu_standing(40, 0.04));
  const CommandResult r = run("track " + (in_ / "one" / "take.skeleton").string() + " " + (in_ / "two").string() +
                              " scripted --out-dir " + out_.string() + " -q");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"take.skeleton.tracked.json", "take.skeleton-2.tracked.json", "scripted.tracked.json",
                        "scripted.report.json", "summary.json"}) {
    EXPECT_TRUE(fs::exists(out_ / f)) << f << "\n" << r.output;
  }
  const json summary = json::parse(read_bytes(out_ / "summary.json"));
  EXPECT_EQ(summary["ok"].get<int>(), 3);
  EXPECT_EQ(summary["files"][2]["frames"].get<int>(), 240);
}

// Arguments batch mode refuses, each with one line and exit 1 (the single form is
// tests/apps/cli_test.cpp, unchanged); a folder with nothing to track is an error row.
TEST_F(BatchCli, UsageErrorsAndEmptyFolder) {
  write(in_ / "a.skeleton", ntu_standing(40, 0.03));
  CommandResult r = run("track " + (in_ / "a.skeleton").string() + " scripted -q");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("several inputs need --out-dir"), std::string::npos) << r.output;
  r = run("track scripted --out-dir " + out_.string() + " --html x.html -q");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("--html"), std::string::npos) << r.output;
  r = run("track scripted --out-dir " + out_.string() + " --out t.json -q");
  EXPECT_NE(r.exit_code, 0) << r.output;
  r = run("track " + (in_ / "a.skeleton").string() + " --out-dir " + (in_ / "a.skeleton" / "x").string() + " -q");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("cannot create the folder"), std::string::npos) << r.output;

  fs::create_directories(dir_ / "empty");
  r = run("track " + (dir_ / "empty").string() + " " + (in_ / "a.skeleton").string() + " --out-dir " + out_.string() +
          " -q");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  const json summary = json::parse(read_bytes(out_ / "summary.json"));
  ASSERT_EQ(summary["files"].size(), 2u);
  EXPECT_EQ(summary["files"][0]["status"], "failed");
  EXPECT_NE(summary["files"][0]["error"].get<std::string>().find("no recordings or skeleton files"), std::string::npos);
  EXPECT_EQ(summary["files"][1]["status"], "ok");
}

// A recording folder (the virtual Kinect's, skeleton only) among the inputs of a folder:
// tracked under the folder's name, compared with its ground truth.
TEST_F(BatchCli, RecordingFoldersInAFolder) {
  const CommandResult s = run("synth --skeleton-only --no-anatomy --no-silhouettes --detail light --motion t_pose "
                              "--speed 4 -q --out " + (in_ / "rec").string());
  if (no_gl(s.output, s.exit_code)) GTEST_SKIP() << s.output;
  ASSERT_EQ(s.exit_code, 0) << s.output;
  write(in_ / "b.skeleton", ntu_standing(40, 0.03));
  const CommandResult r = run("track " + in_.string() + " --out-dir " + out_.string() + " -q");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const json summary = json::parse(read_bytes(out_ / "summary.json"));
  ASSERT_EQ(summary["files"].size(), 2u);
  EXPECT_EQ(summary["files"][0]["name"], "b");
  EXPECT_EQ(summary["files"][1]["name"], "rec");
  const json report = json::parse(read_bytes(out_ / "rec.report.json"));
  EXPECT_TRUE(report.contains("truth")) << "ground_truth.json beside the recording";
}

// ---- Interrupts --------------------------------------------------------------------------

// The program started in the background with its output in `log`; SIGINT is not ignored in
// it (posix_spawn from the test process), as in a terminal.
struct Background {
  pid_t pid = -1;
  fs::path log;
  int exit_code = -1;

  Background(const std::vector<std::string>& args, fs::path log_file) : log(std::move(log_file)) {
    std::vector<std::string> argv_s{ANATOMIRROR_BINARY};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    if (posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&actions);
  }
  ~Background() {
    if (pid > 0 && exit_code < 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  bool running() {
    if (exit_code >= 0) return false;
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return false;
    }
    return true;
  }
  // Waits until `ready()` or the program ends (false), at most `seconds`.
  template <class F>
  bool wait_for(F ready, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      if (ready()) return true;
      if (!running()) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  int finish(double seconds) {
    wait_for([] { return false; }, seconds);
    return exit_code;
  }
  std::string output() const { return read_bytes(log); }
};

// Ctrl-C during a long render: it stops at the next frame, finishes the video of the frames
// so far and renames it into place with its contact sheet, says so, and exits 130.
// Ctrl-C during `run`: the video and run.json of the frames so far, renamed into place, exit 130.
TEST(InterruptCli, RunKeepsTheFramesSoFar) {
  const fs::path dir = scratch_dir("interrupt_run");
  fs::remove(dir / "overlay.mp4");
  fs::remove(dir / "run.json");
  Background p({"run", "builtin:seed=3;motion=squat,hand_crossing,arm_raises;detail=light", "--detail", "light", "--scale", "0.25", "-q", "--out",
                (dir / "overlay.mp4").string(), "--report", (dir / "run.json").string()},
               dir / "log.txt");
  ASSERT_GT(p.pid, 0);
  const bool started = p.wait_for([&] { return fs::exists(dir / "overlay.part.mp4"); }, 120);
  if (!started && no_gl(p.output(), p.exit_code)) GTEST_SKIP() << p.output();
  ASSERT_TRUE(started) << p.output();
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_EQ(kill(p.pid, SIGINT), 0);
  const int code = p.finish(120);
  const std::string out = p.output();
  EXPECT_EQ(code, 130) << out;
  EXPECT_NE(out.find("interrupted (SIGINT) after "), std::string::npos) << out;
  ASSERT_TRUE(fs::exists(dir / "overlay.mp4")) << out;
  ASSERT_TRUE(fs::exists(dir / "run.json")) << out;
  EXPECT_FALSE(fs::exists(dir / "overlay.part.mp4"));
  EXPECT_FALSE(fs::exists(dir / "run.json.part"));
  std::ifstream in(dir / "run.json");
  const json j = json::parse(in);
  EXPECT_TRUE(j["interrupted"].get<bool>());
  EXPECT_LT(j["frames"].get<int>(), j["frames_total"].get<int>());
  EXPECT_EQ(j["per_frame"].size(), j["frames"].get<std::size_t>());
}

TEST(InterruptCli, RenderKeepsTheVideoSoFar) {
  const fs::path dir = scratch_dir("interrupt_render");
  // 240 frames at 1920 x 1080 in software: many seconds, so the signal lands mid-take.
  Background p({"render", "scripted", "--detail", "light", "-q", "--out", (dir / "overlay.mp4").string()},
               dir / "log.txt");
  ASSERT_GT(p.pid, 0);
  // The temporary video is opened just before the first frame is drawn.
  const bool started = p.wait_for([&] { return fs::exists(dir / "overlay.part.mp4"); }, 120);
  if (!started && no_gl(p.output(), p.exit_code)) GTEST_SKIP() << p.output();
  ASSERT_TRUE(started) << p.output();
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  ASSERT_EQ(kill(p.pid, SIGINT), 0);
  const int code = p.finish(60);
  const std::string out = p.output();
  EXPECT_EQ(code, 130) << out;
  EXPECT_NE(out.find("interrupted (SIGINT) after "), std::string::npos) << out;
  EXPECT_EQ(out.find("after 240 of 240"), std::string::npos) << out;
  ASSERT_TRUE(fs::exists(dir / "overlay.mp4")) << out;
  EXPECT_GT(fs::file_size(dir / "overlay.mp4"), 1000u);
  EXPECT_EQ(read_bytes(dir / "overlay.mp4").substr(4, 4), "ftyp") << "not an MP4";
  EXPECT_TRUE(fs::exists(dir / "overlay_sheet.png"));
  EXPECT_FALSE(fs::exists(dir / "overlay.part.mp4")) << "temporary left behind";
}

// Ctrl-C while synth writes its recording: the unfinished <out>.partial is removed and
// nothing is left that looks like a recording; exit 130. A recording already at <out> stays.
TEST(InterruptCli, SynthLeavesNoPartialRecording) {
  const fs::path dir = scratch_dir("interrupt_synth");
  fs::create_directories(dir / "rec");
  write(dir / "rec" / "manifest.json", "{\"an\": \"older recording\"}\n");
  Background p({"synth", "--motion", "t_pose", "--detail", "light", "--no-anatomy", "--no-silhouettes", "--colour",
                "jpeg", "-q", "--out", (dir / "rec").string()},
               dir / "log.txt");
  ASSERT_GT(p.pid, 0);
  // The depth folder appears with the first frame written.
  const bool started = p.wait_for([&] { return fs::exists(dir / "rec.partial" / "depth"); }, 120);
  if (!started && no_gl(p.output(), p.exit_code)) GTEST_SKIP() << p.output();
  ASSERT_TRUE(started) << p.output();
  ASSERT_EQ(kill(p.pid, SIGINT), 0);
  const int code = p.finish(60);
  const std::string out = p.output();
  EXPECT_EQ(code, 130) << out;
  EXPECT_NE(out.find("interrupted (SIGINT)"), std::string::npos) << out;
  EXPECT_NE(out.find("nothing written"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "rec.partial")) << out;
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find("rec.partial"), std::string::npos) << e.path();
  }
  EXPECT_EQ(read_bytes(dir / "rec" / "manifest.json"), "{\"an\": \"older recording\"}\n");
}

// A second signal is not needed and a SIGTERM does the same as SIGINT: track run on the
// built-in virtual Kinect is stopped while it loads (before any frame is tracked), writes
// nothing and exits 130.
TEST(InterruptCli, TrackStoppedWhileLoadingWritesNothing) {
  const fs::path dir = scratch_dir("interrupt_track");
  Background p({"track", "builtin:detail=light", "-q", "--out", (dir / "t.json").string(), "--report",
                (dir / "r.json").string()},
               dir / "log.txt");
  ASSERT_GT(p.pid, 0);
  // Planning the virtual Kinect's session takes seconds; the handler is installed at once.
  p.wait_for([] { return false; }, 1.0);
  if (!p.running()) {
    if (no_gl(p.output(), p.exit_code)) GTEST_SKIP() << p.output();
    FAIL() << "ended before the signal: " << p.output();
  }
  ASSERT_EQ(kill(p.pid, SIGTERM), 0);
  const int code = p.finish(120);
  const std::string out = p.output();
  EXPECT_EQ(code, 130) << out;
  EXPECT_NE(out.find("interrupted (SIGTERM)"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "t.json"));
  EXPECT_FALSE(fs::exists(dir / "r.json"));
}

}  // namespace
}  // namespace anatomirror::test
