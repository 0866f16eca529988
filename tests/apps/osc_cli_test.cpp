// `anatomirror send` into `anatomirror track osc://…` on loopback (issue 22): the frames arrive,
// a stream that stops ends with its outputs, no sender is a clear error, a sender restarting
// with new body ids goes on; and send's bad arguments.
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "support/cli.hpp"
#include "support/data.hpp"

namespace anatomirror::test {
namespace {

// A UDP port free a moment ago (the receiver is another process: it cannot be told port 0).
int free_udp_port() {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

std::filesystem::path ntu(const char* name) { return shared_data() / "ntu_skeleton" / name; }

// Runs `track osc://127.0.0.1:PORT` in the background, then `sends` (shell commands), and
// returns track's result.
CommandResult track_while(const std::filesystem::path& dir, int port, const std::string& sends) {
  const std::string url = "osc://127.0.0.1:" + std::to_string(port);
  const std::string track = std::string(ANATOMIRROR_BINARY) + " track " + url + " --idle-timeout 1 -q --out " +
                            (dir / "t.json").string() + " --report " + (dir / "r.json").string();
  CommandResult sent = run_shell("(" + track + " > " + (dir / "track.log").string() + " 2>&1; echo $? > " +
                                 (dir / "rc").string() + ") & sleep 0.4; " + sends + "; wait");
  EXPECT_EQ(sent.exit_code, 0) << sent.output;
  CommandResult r;
  r.output = read_bytes(dir / "track.log");
  std::ifstream rc(dir / "rc");
  rc >> r.exit_code;
  return r;
}

std::string send(const std::filesystem::path& file, int port, const std::string& schema) {
  return std::string(ANATOMIRROR_BINARY) + " send " + file.string() + " --to osc://127.0.0.1:" +
         std::to_string(port) + " --schema " + schema + " --speed 4 -q";
}

TEST(OscCli, KinectV2FramesFromSendAreTracked) {
  const auto file = ntu("S001C001P001R001A001.skeleton");
  ANATOMIRROR_REQUIRE_DATA(file);
  const auto dir = scratch_dir("osc");
  const int port = free_udp_port();
  const CommandResult r = track_while(dir, port, send(file, port, "kinectv2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("stream ended: no frame for 1 s (idle timeout) after 103 frames"), std::string::npos)
      << r.output;
  const auto report = nlohmann::json::parse(read_bytes(dir / "r.json"));
  EXPECT_EQ(report["frames"], 103);  // every frame of the file (all have a body)
  EXPECT_EQ(report["osc"]["datagrams"], 103 * 27);
  EXPECT_EQ(report["osc"]["incomplete_bodies"], 0);
  EXPECT_EQ(report["osc"]["port"], port);
  const auto tracked = nlohmann::json::parse(read_bytes(dir / "t.json"));
  EXPECT_EQ(tracked["frames"].size(), 103u);
}

TEST(OscCli, NoSenderIsAClearErrorAndWritesNothing) {
  const auto dir = scratch_dir("osc");
  const int port = free_udp_port();
  const CommandResult r = track_while(dir, port, "true");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("no frame arrived at all: is the sender running"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "t.json"));
}

TEST(OscCli, ASenderRestartingWithNewBodyIdsGoesOn) {
  const auto a = ntu("S001C001P001R001A001.skeleton"), b = ntu("S001C001P002R001A008.skeleton");
  ANATOMIRROR_REQUIRE_DATA(a);
  ANATOMIRROR_REQUIRE_DATA(b);
  const auto dir = scratch_dir("osc");
  const int port = free_udp_port();
  const CommandResult r = track_while(dir, port, send(a, port, "anatomirror") + "; sleep 0.2; " + send(b, port, "anatomirror"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto report = nlohmann::json::parse(read_bytes(dir / "r.json"));
  EXPECT_EQ(report["frames"], 103 + 65);
  EXPECT_EQ(report["osc"]["sender_restarts"], 1);
  EXPECT_EQ(report["osc"]["body_ids"], 2);
  ASSERT_EQ(report["bodies"].size(), 2u);  // both tracked; the main one is seen in most frames
  EXPECT_EQ(report["bodies"][0]["frames"].get<int>() + report["bodies"][1]["frames"].get<int>(), 103 + 65);
  for (const auto& body : report["bodies"]) EXPECT_EQ(body["main"].get<bool>(), body["frames"].get<int>() == 103);
}

TEST(OscCli, SendRefusesBadArguments) {
  const auto file = ntu("S001C001P001R001A001.skeleton");
  ANATOMIRROR_REQUIRE_DATA(file);
  CommandResult r = run("send " + file.string() + " --schema tuio");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--schema tuio: expected anatomirror"), std::string::npos) << r.output;
  r = run("send " + file.string() + " --to osc://127.0.0.1:99999");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("port '99999'"), std::string::npos) << r.output;
  r = run("send " + file.string() + " --to osc://127.0.0.1:0");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("expected 1 to 65535"), std::string::npos) << r.output;
  r = run("send no_such_file.skeleton");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("no_such_file.skeleton"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace anatomirror::test
