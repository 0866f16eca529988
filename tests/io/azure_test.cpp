#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "anatomirror/io/readers.hpp"
#include "io/io_fixtures.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using core::JointId;
using core::TrackingState;
using test::azure_text;
using test::expect_error;
using test::replace_line;
using test::write_text;

fs::path azure_file() { return test::shared_data() / "azure_kinect_vicon" / "azure_positions.csv"; }

TEST(AzureKinect, SharedRecordingParses) {
  ANATOMIRROR_REQUIRE_DATA(azure_file());
  const Result<core::BodyStream> s = read_azure_kinect_csv(azure_file());
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->frames.size(), 1105u);
  EXPECT_DOUBLE_EQ(s->nominal_fps, 30.0);
  EXPECT_EQ(s->frames.front().timestamp_us, 333500);
  EXPECT_EQ(s->frames.back().timestamp_us, 37133555);

  // Frame 1, PELVIS (44.451725, 85.544258, 2215.282715) mm, +y down → Kinect v2 m, +y up.
  const core::Body& b = s->frames[0].bodies.at(0);
  EXPECT_EQ(b.id, 1u);
  EXPECT_LT((b[JointId::SpineBase].p_D - Eigen::Vector3d(-0.0445, -0.0855, 2.2153)).norm(), 1e-4);
  EXPECT_NEAR(b[JointId::SpineBase].p_D.x(), -0.044451725, 1e-12);
  // SpineShoulder is the midpoint of the clavicles (-109.508469, -160.010712, 1934.789185)
  // and (-154.473663, -167.145844, 1965.685913).
  EXPECT_LT((b[JointId::SpineShoulder].p_D - Eigen::Vector3d(0.131991066, 0.163578278, 1.950237549))
                .norm(),
            1e-9);
  // The subject faces the sensor: their right shoulder has the larger Kinect x.
  EXPECT_GT(b[JointId::ShoulderRight].p_D.x(), b[JointId::ShoulderLeft].p_D.x());
  EXPECT_GT(b[JointId::Head].p_D.y(), b[JointId::SpineBase].p_D.y());
  EXPECT_GT(b[JointId::SpineBase].p_D.y(), b[JointId::FootLeft].p_D.y());
  EXPECT_EQ(b[JointId::HandRight].state, TrackingState::NotTracked);  // HAND_RIGHT (c) = 0
  EXPECT_EQ(b[JointId::KneeRight].state, TrackingState::Inferred);    // KNEE_RIGHT (c) = 1

  int head_above = 0;
  std::array<int, 3> states{};
  for (const core::BodyFrame& f : s->frames) {
    ASSERT_EQ(f.bodies.size(), 1u);
    const core::Body& body = f.bodies[0];
    head_above += body[JointId::Head].p_D.y() > body[JointId::SpineBase].p_D.y();
    for (const core::Joint& j : body.joints) ++states[static_cast<int>(j.state)];
  }
  // The subject bends forward until the head is level with the pelvis near the end
  // (frames 1047-1074); elsewhere the head is above it.
  EXPECT_GE(head_above, 1080);
  // Counted independently from the file over the 25 mapped joints (SpineShoulder: the worse
  // of the two clavicles).
  EXPECT_EQ(states[2], 25877);
  EXPECT_EQ(states[1], 1216);
  EXPECT_EQ(states[0], 532);
}

TEST(AzureKinect, ColumnsAreFoundByName) {
  const fs::path dir = test::scratch_dir("azure_columns");
  std::vector<int> shuffled = test::azure_sdk_order();
  std::mt19937 rng(7);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  const auto a = read_azure_kinect_csv(write_text(dir / "a.csv", azure_text(3)));
  const auto b = read_azure_kinect_csv(write_text(dir / "b.csv", azure_text(3, 1, "\n", shuffled)));
  ASSERT_TRUE(a.ok()) << a.error().message;
  ASSERT_TRUE(b.ok()) << b.error().message;
  ASSERT_EQ(a->frames.size(), 3u);
  ASSERT_EQ(b->frames.size(), 3u);
  for (int j = 0; j < core::kJointCount; ++j) {
    EXPECT_EQ(a->frames[2].bodies[0].joints[j].p_D, b->frames[2].bodies[0].joints[j].p_D);
  }
}

TEST(AzureKinect, ConvertsFrameUnitsAndJoints) {
  const fs::path dir = test::scratch_dir("azure_convert");
  const auto s = read_azure_kinect_csv(write_text(dir / "a.csv", azure_text(2)));
  ASSERT_TRUE(s.ok()) << s.error().message;
  const core::Body& b = s->frames[0].bodies[0];
  const auto& names = test::azure_joint_names();
  auto azure_index = [&](const char* n) {
    return static_cast<int>(std::find_if(names.begin(), names.end(),
                                         [&](const char* m) { return std::string_view(m) == n; }) -
                            names.begin());
  };
  auto expected = [&](const char* n) {
    const auto p = test::azure_position(azure_index(n), 1);  // body_idx 1
    return Eigen::Vector3d(-p[0] / 1000, -p[1] / 1000, p[2] / 1000);
  };
  EXPECT_LT((b[JointId::SpineBase].p_D - expected("PELVIS")).norm(), 1e-12);
  EXPECT_LT((b[JointId::SpineMid].p_D - expected("SPINE_NAVEL")).norm(), 1e-12);
  EXPECT_LT((b[JointId::Neck].p_D - expected("NECK")).norm(), 1e-12);
  EXPECT_LT((b[JointId::Head].p_D - expected("HEAD")).norm(), 1e-12);
  EXPECT_LT((b[JointId::ThumbRight].p_D - expected("THUMB_RIGHT")).norm(), 1e-12);
  EXPECT_LT((b[JointId::FootLeft].p_D - expected("FOOT_LEFT")).norm(), 1e-12);
  EXPECT_LT((b[JointId::SpineShoulder].p_D -
             0.5 * (expected("CLAVICLE_LEFT") + expected("CLAVICLE_RIGHT")))
                .norm(),
            1e-12);
  for (const core::Joint& j : b.joints) {
    EXPECT_EQ(j.state, TrackingState::Tracked);
    EXPECT_EQ(j.q_DJ.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  }
  EXPECT_EQ(s->frames[1].timestamp_us - s->frames[0].timestamp_us, 33333);
}

TEST(AzureKinect, DerivedJointTakesTheWorseState) {
  const fs::path dir = test::scratch_dir("azure_state");
  std::array<int, 32> conf{};
  conf.fill(2);
  conf[4] = 1;   // CLAVICLE_LEFT low
  conf[15] = 0;  // HAND_RIGHT none
  const auto order = test::azure_sdk_order();
  const std::string text =
      test::azure_header(order) + "\n" + test::azure_row(5, 1, order, conf) + "\n";
  const auto s = read_azure_kinect_csv(write_text(dir / "a.csv", text));
  ASSERT_TRUE(s.ok()) << s.error().message;
  const core::Body& b = s->frames[0].bodies[0];
  EXPECT_EQ(b[JointId::SpineShoulder].state, TrackingState::Inferred);
  EXPECT_EQ(b[JointId::HandRight].state, TrackingState::NotTracked);
  EXPECT_EQ(b[JointId::ShoulderLeft].state, TrackingState::Tracked);
}

TEST(AzureKinect, RowsWithOneTimestampAreOneFrame) {
  const fs::path dir = test::scratch_dir("azure_bodies");
  const auto s = read_azure_kinect_csv(write_text(dir / "a.csv", azure_text(4, 2)));
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(s->frames.size(), 4u);
  for (const core::BodyFrame& f : s->frames) {
    ASSERT_EQ(f.bodies.size(), 2u);
    EXPECT_EQ(f.bodies[0].id, 1u);
    EXPECT_EQ(f.bodies[1].id, 2u);
    EXPECT_NE(f.bodies[0][JointId::Head].p_D, f.bodies[1][JointId::Head].p_D);
  }
}

TEST(AzureKinect, CrlfAndLfAgree) {
  const fs::path dir = test::scratch_dir("azure_eol");
  const auto lf = read_azure_kinect_csv(write_text(dir / "lf.csv", azure_text(3)));
  const auto crlf = read_azure_kinect_csv(write_text(dir / "crlf.csv", azure_text(3, 1, "\r\n")));
  ASSERT_TRUE(lf.ok()) << lf.error().message;
  ASSERT_TRUE(crlf.ok()) << crlf.error().message;
  ASSERT_EQ(lf->frames.size(), crlf->frames.size());
  EXPECT_EQ(lf->frames[1].bodies[0][JointId::Head].p_D,
            crlf->frames[1].bodies[0][JointId::Head].p_D);
}

TEST(AzureKinect, HeaderOnlyIsAnEmptyStream) {
  const fs::path dir = test::scratch_dir("azure_header_only");
  const auto s = read_azure_kinect_csv(write_text(dir / "a.csv", azure_text(0)));
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_TRUE(s->frames.empty());
}

// ---- One test per documented error -------------------------------------------------------

class AzureErrors : public ::testing::Test {
 protected:
  Result<core::BodyStream> read(const std::string& text) {
    file_ = write_text(
        test::scratch_dir(::testing::UnitTest::GetInstance()->current_test_info()->name()) /
            "bad.csv",
        text);
    return read_azure_kinect_csv(file_);
  }
  // Line `n` (1-based) of good_ with field k replaced.
  std::string with_field(int n, std::size_t k, const std::string& value) {
    return replace_line(
        good_, n,
        test::replace_field(test::lines_of(good_)[static_cast<std::size_t>(n - 1)], k, value, ';'));
  }
  fs::path file_;
  const std::string good_ = azure_text(3);  // header on line 1, frame f on line f + 2
};

TEST_F(AzureErrors, MissingFile) {
  const fs::path missing = test::scratch_dir("azure_missing") / "nope.csv";
  expect_error(read_azure_kinect_csv(missing), missing, 0, "no such file or directory");
}

TEST_F(AzureErrors, EmptyFile) {
  expect_error(read(""), file_, 1, "file is empty");
  expect_error(read("\r\n\r\n"), file_, 1, "file is empty");
}

TEST_F(AzureErrors, HeaderLacksAColumn) {
  const std::string header = test::lines_of(good_)[0];
  const std::string broken =
      header.substr(0, header.find(";NECK (c)")) + header.substr(header.find(";CLAVICLE_LEFT (c)"));
  const auto r = read(replace_line(good_, 1, broken));
  expect_error(r, file_, 1, "header lacks column 'NECK (c)'");
  expect_error(read(replace_line(good_, 1, "time;body;x")), file_, 1,
               "header lacks column 'timestamp'");
}

TEST_F(AzureErrors, DuplicateColumn) {
  expect_error(read(replace_line(good_, 1, test::lines_of(good_)[0] + ";PELVIS (x)")), file_, 1,
               "appears twice");
}

TEST_F(AzureErrors, WrongColumnCount) {
  const std::string row = test::lines_of(good_)[2];
  expect_error(read(replace_line(good_, 3, row.substr(0, row.rfind(';')))), file_, 3,
               "wrong number of columns");
  expect_error(read(replace_line(good_, 4, row + ";1")), file_, 4, "wrong number of columns");
}

TEST_F(AzureErrors, TruncatedFileFailsOnTheCutLine) {
  expect_error(read(good_.substr(0, good_.size() - 30)), file_, 4, "wrong number of columns");
}

TEST_F(AzureErrors, GarbageToken) {
  const auto r = read(with_field(3, 5, "12x.5"));  // PELVIS (z)
  expect_error(r, file_, 3, "PELVIS (z) is not a number");
  EXPECT_NE(r.error().message.find("'12x.5'"), std::string::npos) << r.error().message;
  expect_error(read(with_field(2, 0, "soon")), file_, 2, "timestamp is not an integer");
  expect_error(read(with_field(2, 1, "-3")), file_, 2, "body_idx is negative");
}

TEST_F(AzureErrors, NanAndInfinity) {
  expect_error(read(with_field(3, 3, "nan")), file_, 3, "PELVIS (x) is not finite");
  expect_error(read(with_field(3, 4, "inf")), file_, 3, "PELVIS (y) is not finite");
}

TEST_F(AzureErrors, BadConfidence) {
  const auto r = read(with_field(2, 2, "5"));
  expect_error(r, file_, 2, "PELVIS (c) is not a confidence level");
  EXPECT_NE(r.error().message.find("got 5"), std::string::npos) << r.error().message;
}

TEST_F(AzureErrors, AbsurdPosition) {
  expect_error(read(with_field(2, 5, "-5")), file_, 2, "PELVIS z is not in front of the sensor");
  expect_error(read(with_field(2, 3, "12000")), file_, 2, "PELVIS x is out of range");
}

TEST_F(AzureErrors, TimestampGoesBack) {
  const auto r = read(with_field(4, 0, "900"));
  expect_error(r, file_, 4, "timestamp does not increase");
  EXPECT_NE(r.error().message.find("line 3"), std::string::npos) << r.error().message;
}

TEST_F(AzureErrors, RepeatedBodyInOneTimestamp) {
  expect_error(read(with_field(3, 0, "1000")), file_, 3, "body_idx repeats");
}

}  // namespace
}  // namespace anatomirror::io
