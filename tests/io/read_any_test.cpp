#include <gtest/gtest.h>

#include <string>

#include "anatomirror/io/readers.hpp"
#include "anatomirror/io/recording.hpp"
#include "io/io_fixtures.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using test::expect_error;
using test::write_text;

constexpr std::string_view kUnknown =
    "unknown input format (expected .skeleton, .bvh, Azure Kinect .csv or a recording folder)";

TEST(DetectFormat, ByFolderExtensionAndHeader) {
  const fs::path dir = test::scratch_dir("detect_format");
  const fs::path ntu = write_text(dir / "a.skeleton", test::ntu_text({1}));
  const fs::path ntu_upper = write_text(dir / "B.SKELETON", test::ntu_text({1}));
  const fs::path bvh = write_text(dir / "a.bvh", "HIERARCHY\n");
  const fs::path azure = write_text(dir / "a.csv", test::azure_text(1));
  const fs::path rec = dir / "rec";
  ASSERT_TRUE(write_recording(rec, core::BodyStream{}).ok());

  EXPECT_EQ(detect_format(ntu).value(), StreamFormat::NtuSkeleton);
  EXPECT_EQ(detect_format(ntu_upper).value(), StreamFormat::NtuSkeleton);
  EXPECT_EQ(detect_format(bvh).value(), StreamFormat::Bvh);
  EXPECT_EQ(detect_format(azure).value(), StreamFormat::AzureKinectCsv);
  EXPECT_EQ(detect_format(rec).value(), StreamFormat::Recording);
}

TEST(DetectFormat, UnknownInputs) {
  const fs::path dir = test::scratch_dir("detect_unknown");
  const fs::path other_csv = write_text(dir / "vicon.csv", "LFHD (x);LFHD (y)\n1;2\n");
  const fs::path txt = write_text(dir / "notes.txt", "hello\n");
  const fs::path empty_csv = write_text(dir / "empty.csv", "");
  fs::create_directories(dir / "folder");
  for (const fs::path& p : {other_csv, txt, empty_csv, dir / "folder"}) {
    const auto r = detect_format(p);
    expect_error(r, p, 0, kUnknown);
    EXPECT_EQ(r.error().message, p.string() + ": " + std::string(kUnknown));
  }
}

TEST(DetectFormat, MissingPath) {
  const fs::path missing = test::scratch_dir("detect_missing") / "nothing.skeleton";
  const auto r = detect_format(missing);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, missing.string() + ": no such file or directory");
  expect_error(read_any(missing), missing, 0, "no such file or directory");
}

TEST(ReadAny, DispatchesToEachReader) {
  const fs::path dir = test::scratch_dir("read_any");
  const fs::path ntu = write_text(dir / "a.skeleton", test::ntu_text({1, 0, 2}));
  const fs::path azure = write_text(dir / "a.csv", test::azure_text(4));
  const fs::path rec = dir / "rec";
  const auto from_ntu = read_any(ntu);
  ASSERT_TRUE(from_ntu.ok()) << from_ntu.error().message;
  EXPECT_EQ(from_ntu->frames.size(), 3u);
  ASSERT_TRUE(write_recording(rec, *from_ntu).ok());

  const auto from_rec = read_any(rec);
  ASSERT_TRUE(from_rec.ok()) << from_rec.error().message;
  EXPECT_EQ(from_rec->frames.size(), 3u);
  EXPECT_EQ(from_rec->source, from_ntu->source);
  EXPECT_EQ(from_rec->frames[2].bodies.size(), 2u);

  const auto from_azure = read_any(azure);
  ASSERT_TRUE(from_azure.ok()) << from_azure.error().message;
  EXPECT_EQ(from_azure->frames.size(), 4u);

  // Errors pass through unchanged.
  const fs::path bad = write_text(dir / "bad.skeleton", "");
  EXPECT_EQ(read_any(bad).error().message, read_ntu_skeleton(bad).error().message);
}

TEST(ReadAny, BvhGoesToTheBvhReader) {
  const fs::path bvh = test::shared_data() / "bvh" / "02_01.bvh";
  ANATOMIRROR_REQUIRE_DATA(bvh);
  const auto any = read_any(bvh);
  const auto direct = read_bvh(bvh);
  ASSERT_EQ(any.ok(), direct.ok());
  if (any.ok()) {
    EXPECT_EQ(any->frames.size(), direct->frames.size());
  } else {
    EXPECT_EQ(any.error().message, direct.error().message);
  }
}

TEST(ReadAny, SharedFilesOfEachFormat) {
  const fs::path ntu = test::shared_data() / "ntu_skeleton" / "S001C001P001R001A001.skeleton";
  const fs::path azure = test::shared_data() / "azure_kinect_vicon" / "azure_positions.csv";
  const fs::path orientations =
      test::shared_data() / "azure_kinect_vicon" / "azure_orientations.csv";
  const fs::path vicon = test::shared_data() / "azure_kinect_vicon" / "vicon.csv";
  ANATOMIRROR_REQUIRE_DATA(ntu);
  ANATOMIRROR_REQUIRE_DATA(azure);
  EXPECT_EQ(detect_format(ntu).value(), StreamFormat::NtuSkeleton);
  EXPECT_EQ(detect_format(azure).value(), StreamFormat::AzureKinectCsv);
  EXPECT_FALSE(detect_format(vicon).ok());
  // The orientation file has the same header start but quaternions instead of positions.
  ASSERT_EQ(detect_format(orientations).value(), StreamFormat::AzureKinectCsv);
  expect_error(read_any(orientations), orientations, 1, "orientation file, not a position file");
  const auto s = read_any(azure);
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->frames.size(), 1105u);
}

}  // namespace
}  // namespace anatomirror::io
