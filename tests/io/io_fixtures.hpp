#pragma once
/// Small synthetic inputs for the io readers' tests: valid NTU and Azure Kinect texts built
/// by hand (so each bad-input test can break exactly one thing), file helpers, and the
/// error-message expectation every bad-input test uses.

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "anatomirror/core/result.hpp"

namespace anatomirror::test {

/// Writes `text` to `file` byte for byte and returns `file`.
inline std::filesystem::path write_text(const std::filesystem::path& file, std::string_view text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  return file;
}

/// The bytes of `file`.
inline std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// `text` split at '\n' (the pieces keep any '\r').
inline std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t lf = text.find('\n', start);
    if (lf == std::string::npos) lf = text.size();
    out.push_back(text.substr(start, lf - start));
    start = lf + 1;
  }
  return out;
}

/// `text` with its 1-based line `number` replaced by `line` (LF line ends).
inline std::string replace_line(const std::string& text, int number, const std::string& line) {
  std::vector<std::string> lines = lines_of(text);
  lines.at(static_cast<std::size_t>(number - 1)) = line;
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  return out;
}

/// The first `count` lines of `text` (LF line ends).
inline std::string first_lines(const std::string& text, int count) {
  std::vector<std::string> lines = lines_of(text);
  std::string out;
  for (int i = 0; i < count && i < static_cast<int>(lines.size()); ++i)
    out += lines[static_cast<std::size_t>(i)] + "\n";
  return out;
}

inline std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.7g", v);
  return buf;
}

/// Joints whose orientation the Kinect SDK writes as all zeros.
inline bool is_ntu_leaf(int j) { return j == 3 || j == 15 || j == 19 || (j >= 21 && j <= 24); }

/// One NTU joint line of the synthetic stream: positions a plausible standing body 3 m
/// away, orientation (w, x, y, z) = (0.9, 0.3, 0.3, 0.1) (exactly unit, and asymmetric so
/// the W X Y Z order is visible) or zeros for leaves; HandLeft (7) inferred, others tracked.
inline std::string ntu_joint_line(int frame, int body, int j) {
  const double x = -0.6 + 0.05 * j + 0.5 * body, y = 0.6 - 0.05 * j,
               z = 3.0 + 0.01 * j + 0.001 * frame;
  const bool leaf = is_ntu_leaf(j);
  std::string s = fmt(x) + " " + fmt(y) + " " + fmt(z) + " " + fmt(364.8 * x / z + 257.7) + " " +
                  fmt(-368.0 * y / z + 208.7) + " " + fmt(1055.2 * x / z + 976.4) + " " +
                  fmt(-1040.3 * y / z + 562.4);
  s += leaf ? " 0 0 0 0" : " 0.9 0.3 0.3 0.1";
  s += j == 7 ? " 1" : " 2";
  return s;
}

/// The tracking id of synthetic body `b`.
inline std::uint64_t ntu_body_id(int b) {
  return 72057594037931101ULL + static_cast<std::uint64_t>(b);
}

/// A valid NTU .skeleton text with `bodies[f]` bodies in frame f, lines ended by `eol`.
/// With one body in frame 0: line 1 frame count, 2 body count, 3 body line, 4 joint count,
/// 5 + j joint j.
inline std::string ntu_text(const std::vector<int>& bodies, std::string_view eol = "\n") {
  std::string s = std::to_string(bodies.size()) + std::string(eol);
  for (std::size_t f = 0; f < bodies.size(); ++f) {
    s += std::to_string(bodies[f]) + std::string(eol);
    for (int b = 0; b < bodies[f]; ++b) {
      s += std::to_string(ntu_body_id(b)) + " 0 1 1 1 1 0 0.02764709 0.05745083 2" +
           std::string(eol);
      s += "25" + std::string(eol);
      for (int j = 0; j < 25; ++j)
        s += ntu_joint_line(static_cast<int>(f), b, j) + std::string(eol);
    }
  }
  return s;
}

/// The 32 Azure Kinect joints, k4abt_joint_id_t order.
inline const std::array<const char*, 32>& azure_joint_names() {
  static const std::array<const char*, 32> names = {
      "PELVIS",        "SPINE_NAVEL",    "SPINE_CHEST",    "NECK",        "CLAVICLE_LEFT",
      "SHOULDER_LEFT", "ELBOW_LEFT",     "WRIST_LEFT",     "HAND_LEFT",   "HANDTIP_LEFT",
      "THUMB_LEFT",    "CLAVICLE_RIGHT", "SHOULDER_RIGHT", "ELBOW_RIGHT", "WRIST_RIGHT",
      "HAND_RIGHT",    "HANDTIP_RIGHT",  "THUMB_RIGHT",    "HIP_LEFT",    "KNEE_LEFT",
      "ANKLE_LEFT",    "FOOT_LEFT",      "HIP_RIGHT",      "KNEE_RIGHT",  "ANKLE_RIGHT",
      "FOOT_RIGHT",    "HEAD",           "NOSE",           "EYE_LEFT",    "EAR_LEFT",
      "EYE_RIGHT",     "EAR_RIGHT"};
  return names;
}

/// Synthetic Azure joint k position, mm in the Azure depth frame (+y down).
inline std::array<double, 3> azure_position(int k, int body) {
  return {100.0 * k - 1600.0 + 300.0 * body, -500.0 + 40.0 * k, 2000.0 + 5.0 * k};
}

/// One Azure row for the header joint order `order` (indices into azure_joint_names()).
/// `confidence[k]` per Azure joint k.
inline std::string azure_row(long long t, int body, const std::vector<int>& order,
                             const std::array<int, 32>& confidence) {
  std::string s = std::to_string(t) + ";" + std::to_string(body);
  for (int k : order) {
    const auto p = azure_position(k, body);
    for (const std::string& v : {std::to_string(confidence[static_cast<std::size_t>(k)]), fmt(p[0]),
                                 fmt(p[1]), fmt(p[2])}) {
      s += ';';
      s += v;
    }
  }
  return s;
}

/// The header for joint order `order`.
inline std::string azure_header(const std::vector<int>& order) {
  std::string s = "timestamp;body_idx";
  for (int k : order) {
    const std::string n = azure_joint_names()[static_cast<std::size_t>(k)];
    s += ";" + n + " (c);" + n + " (x);" + n + " (y);" + n + " (z)";
  }
  return s;
}

inline std::vector<int> azure_sdk_order() {
  std::vector<int> order(32);
  for (int k = 0; k < 32; ++k) order[static_cast<std::size_t>(k)] = k;
  return order;
}

/// A valid Azure CSV: `frames` frames 33,333 µs apart starting at 1000 µs, `bodies` bodies
/// (body_idx 1, 2, …) per frame, all joints at confidence 2. Line 1 header; with one body,
/// frame f is line f + 2.
inline std::string azure_text(int frames, int bodies = 1, std::string_view eol = "\n",
                              const std::vector<int>& order = azure_sdk_order()) {
  std::array<int, 32> conf{};
  conf.fill(2);
  std::string s = azure_header(order) + std::string(eol);
  for (int f = 0; f < frames; ++f) {
    for (int b = 0; b < bodies; ++b)
      s += azure_row(1000 + 33333LL * f, b + 1, order, conf) + std::string(eol);
  }
  return s;
}

/// Field `k` (0-based, `sep`-separated) of a line replaced by `value`.
inline std::string replace_field(const std::string& line, std::size_t k, const std::string& value,
                                 char sep) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t at = line.find(sep, start);
    fields.push_back(line.substr(start, at == std::string::npos ? std::string::npos : at - start));
    if (at == std::string::npos) break;
    start = at + 1;
  }
  fields.at(k) = value;
  std::string out;
  for (std::size_t i = 0; i < fields.size(); ++i) out += (i ? std::string(1, sep) : "") + fields[i];
  return out;
}

/// Expects `r` to have failed with a one-line message that names `file`, the 1-based `line`
/// (0: no line number expected) and contains `phrase`.
template <typename R>
void expect_error(const R& r, const std::filesystem::path& file, int line,
                  std::string_view phrase) {
  ASSERT_FALSE(r.ok()) << "expected failure reading " << file;
  const std::string& m = r.error().message;
  const std::string where =
      line > 0 ? file.string() + ":" + std::to_string(line) + ":" : file.string();
  EXPECT_NE(m.find(where), std::string::npos) << m << "\n  should name " << where;
  EXPECT_NE(m.find(phrase), std::string::npos) << m << "\n  should contain '" << phrase << "'";
  EXPECT_EQ(m.find('\n'), std::string::npos) << "message is not one line: " << m;
}

}  // namespace anatomirror::test
