// Seeded mutation fuzzing of every text reader: truncations, byte flips, insertions,
// deletions and duplicated lines of a small valid file. Each mutant must be read or
// rejected with a one-line message naming the file, never crash or throw (tinygltf's
// "loading is expected to fail, but not crash"). Run under `make test-asan` for memory errors,
// with ANATOMIRROR_FUZZ_MUTANTS=20000 for a longer run.

#include <gtest/gtest.h>

#include <cstdlib>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "anatomirror/io/readers.hpp"
#include "anatomirror/io/recording.hpp"
#include "io/io_fixtures.hpp"
#include "support/data.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;

// 400 mutants per reader by default; ANATOMIRROR_FUZZ_MUTANTS=N runs more (e.g. under ASan).
int mutants_per_reader() {
  const char* n = std::getenv("ANATOMIRROR_FUZZ_MUTANTS");
  return n != nullptr && std::atoi(n) > 0 ? std::atoi(n) : 400;
}

// Bytes that matter to the parsers, plus anything at all.
char interesting_byte(std::mt19937& rng) {
  static constexpr std::string_view kSpecial = "0123456789-+.eE \t\r\n;,nainf\"{}[]:";
  if (rng() % 4 == 0) return static_cast<char>(rng() % 256);
  return kSpecial[rng() % kSpecial.size()];
}

std::string mutate(const std::string& good, std::mt19937& rng) {
  std::string s = good;
  const int kind = static_cast<int>(rng() % 5);
  auto pos = [&](std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng() % n); };
  switch (kind) {
    case 0:  // truncate
      s.resize(pos(s.size() + 1));
      break;
    case 1:  // overwrite 1-8 bytes
      for (int i = 0, n = 1 + static_cast<int>(rng() % 8); i < n && !s.empty(); ++i)
        s[pos(s.size())] = interesting_byte(rng);
      break;
    case 2:  // insert 1-8 bytes
      for (int i = 0, n = 1 + static_cast<int>(rng() % 8); i < n; ++i)
        s.insert(pos(s.size() + 1), 1, interesting_byte(rng));
      break;
    case 3: {  // delete a span
      const std::size_t at = pos(s.size());
      s.erase(at, 1 + pos(40));
      break;
    }
    default: {  // duplicate a line
      const std::size_t at = s.rfind('\n', pos(s.size()));
      const std::size_t start = at == std::string::npos ? 0 : at + 1;
      const std::size_t end = s.find('\n', start);
      const std::string line =
          s.substr(start, end == std::string::npos ? std::string::npos : end - start + 1);
      s.insert(start, line);
      break;
    }
  }
  return s;
}

// Runs `read` on mutants_per_reader() mutants of `good` written to `file`.
template <typename Read>
void fuzz(const std::string& name, const fs::path& file, const std::string& good, Read read,
          const fs::path& named_in_errors, unsigned seed) {
  std::mt19937 rng(seed);
  const int count = mutants_per_reader();
  int rejected = 0;
  for (int i = 0; i < count; ++i) {
    const std::string mutant = mutate(good, rng);
    test::write_text(file, mutant);
    const auto r = read();
    if (r.ok()) continue;
    ++rejected;
    const std::string& m = r.error().message;
    ASSERT_FALSE(m.empty()) << name << " mutant " << i;
    ASSERT_EQ(m.find('\n'), std::string::npos) << name << " mutant " << i << ": " << m;
    ASSERT_NE(m.find(named_in_errors.string()), std::string::npos)
        << name << " mutant " << i << ": " << m;
  }
  // Many mutants break something (not all: whitespace, ignored fields); the readers notice.
  EXPECT_GT(rejected, count / 10) << name;
}

TEST(ReaderFuzz, NtuSkeleton) {
  const fs::path file = test::scratch_dir("fuzz_ntu") / "m.skeleton";
  fuzz(
      "ntu", file, test::ntu_text({1, 0, 2}), [&] { return read_ntu_skeleton(file); }, file, 1);
  fuzz(
      "ntu crlf", file, test::ntu_text({2}, "\r\n"), [&] { return read_ntu_skeleton(file); }, file,
      2);
}

TEST(ReaderFuzz, AzureKinectCsv) {
  const fs::path file = test::scratch_dir("fuzz_azure") / "m.csv";
  fuzz(
      "azure", file, test::azure_text(3, 2), [&] { return read_azure_kinect_csv(file); }, file, 3);
}

TEST(ReaderFuzz, RecordingBodiesAndManifest) {
  const fs::path dir = test::scratch_dir("fuzz_recording");
  core::BodyStream s;
  s.source = "fuzz";
  for (int f = 0; f < 3; ++f) {
    core::BodyFrame frame;
    frame.timestamp_us = 33333 * f;
    if (f > 0) frame.bodies.resize(static_cast<std::size_t>(f));
    for (core::Body& b : frame.bodies) {
      for (core::Joint& j : b.joints) j.p_D = Eigen::Vector3d(0.1, 0.2, 2.5);
    }
    s.frames.push_back(frame);
  }
  ASSERT_TRUE(write_recording(dir, s).ok());
  const std::string bodies = test::read_text(dir / "bodies.csv");
  const std::string manifest = test::read_text(dir / "manifest.json");
  auto read = [&] { return read_recording(dir); };
  fuzz("bodies.csv", dir / "bodies.csv", bodies, read, dir, 4);
  test::write_text(dir / "bodies.csv", bodies);
  fuzz("manifest.json", dir / "manifest.json", manifest, read, dir, 5);
}

TEST(ReaderFuzz, ReadAnyOnMutatedFiles) {
  const fs::path dir = test::scratch_dir("fuzz_any");
  const fs::path file = dir / "m.csv";
  fuzz(
      "read_any csv", file, test::azure_text(2), [&] { return read_any(file); }, file, 6);
}

}  // namespace
}  // namespace anatomirror::io
