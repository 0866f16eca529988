#pragma once
/// Paths to the shared real data, injected by CMake; tests skip when it is absent.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace anatomirror::test {

inline std::filesystem::path shared_data() { return ANATOMIRROR_SHARED_DATA; }

/// A fresh, empty scratch folder under the build tree, named after the caller and the running
/// test (CTest runs tests in parallel processes, so two tests never share one).
inline std::filesystem::path scratch_dir(const std::string& name) {
  std::string test = "no_test";
  if (const auto* info = ::testing::UnitTest::GetInstance()->current_test_info()) {
    test = std::string(info->test_suite_name()) + "." + info->name();
    for (char& c : test) {
      if (c == '/') c = '_';
    }
  }
  std::filesystem::path p = std::filesystem::path(ANATOMIRROR_TEST_TMP) / test / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

/// The whole file as bytes ("" if it cannot be read).
inline std::string read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace anatomirror::test

/// Skips the current test when a shared-data path is missing.
#define ANATOMIRROR_REQUIRE_DATA(path)                                            \
  do {                                                                            \
    if (!std::filesystem::exists(path)) GTEST_SKIP() << "no shared data at " << (path); \
  } while (0)
