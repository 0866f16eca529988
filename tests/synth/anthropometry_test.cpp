#include "anatomirror/synth/anthropometry.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "support/data.hpp"

namespace anatomirror::synth {
namespace {

struct Anchor {
  const char* name;
  double mean_m, sd_m, mean_f, sd_f;
};

// anchors.md §5 (ANSUR II per-subject ratios, mean ± SD).
constexpr Anchor kAnchors[] = {
    {"upper arm", 0.191, 0.006, 0.191, 0.007}, {"forearm", 0.153, 0.006, 0.148, 0.007},
    {"hand", 0.110, 0.004, 0.111, 0.005},      {"thigh", 0.233, 0.012, 0.233, 0.011},
    {"shank", 0.225, 0.008, 0.230, 0.009},     {"foot", 0.154, 0.005, 0.151, 0.005},
    {"trunk", 0.306, 0.015, 0.298, 0.013},     {"biacromial breadth", 0.237, 0.010, 0.224, 0.010},
    {"hip breadth", 0.197, 0.013, 0.217, 0.015},
};

std::filesystem::path write(const std::string& name, const std::string& text) {
  const auto p = test::scratch_dir("ansur") / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

}  // namespace

TEST(Anthropometry, ReproducesTheAnchorRatiosFromTheRawTables) {
  const auto dir = test::shared_data() / "ansur2";
  ANATOMIRROR_REQUIRE_DATA(dir);
  auto men = io::read_ansur_csv(dir / "ANSUR_II_MALE_Public.csv");
  auto women = io::read_ansur_csv(dir / "ANSUR_II_FEMALE_Public.csv");
  ASSERT_TRUE(men.ok()) << men.error().message;
  ASSERT_TRUE(women.ok()) << women.error().message;
  EXPECT_EQ(men->size(), 4082u);
  EXPECT_EQ(women->size(), 1986u);
  EXPECT_NEAR((*men)[0].dimension_m.at("stature"), 1.776, 0.3);  // metres, not mm
  auto rm = segment_ratios(*men, "Male");
  auto rf = segment_ratios(*women, "Female");
  ASSERT_TRUE(rm.ok());
  ASSERT_TRUE(rf.ok());
  for (const Anchor& a : kAnchors) {
    bool found = false;
    for (size_t i = 0; i < rm->size(); ++i) {
      if ((*rm)[i].name != a.name) continue;
      found = true;
      EXPECT_NEAR((*rm)[i].mean, a.mean_m, 0.0015) << a.name;
      EXPECT_NEAR((*rm)[i].sd, a.sd_m, 0.0015) << a.name;
      EXPECT_NEAR((*rf)[i].mean, a.mean_f, 0.0015) << a.name;
      EXPECT_NEAR((*rf)[i].sd, a.sd_f, 0.0015) << a.name;
    }
    EXPECT_TRUE(found) << a.name;
  }
  EXPECT_FALSE(segment_ratios(*men, "Female").ok());
}

TEST(AnsurReader, RejectsBadTables) {
  const std::string header = "subjectid,stature,handlength,Gender\n";
  struct Case {
    std::string text, line, phrase;
  } cases[] = {
      {"", ":1:", "empty"},
      {"a,b,c\n1,2,3\n", ":1:", "stature or Gender"},
      {header, ":2:", "no subject rows"},
      {header + "1,1756,190,Male\n2,1700,Male\n", ":3:", "wrong number of fields"},
      {header + "1,1756,190,Male\n2,tall,190,Male\n", ":3:", "stature is not an integer"},
      {header + "1,1756,99999,Male\n", ":2:", "not a plausible body dimension"},
  };
  int k = 0;
  for (const Case& c : cases) {
    const auto p = write("bad" + std::to_string(k++) + ".csv", c.text);
    auto r = io::read_ansur_csv(p);
    ASSERT_FALSE(r.ok()) << c.phrase;
    EXPECT_NE(r.error().message.find(p.filename().string() + c.line), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find(c.phrase), std::string::npos) << r.error().message;
  }
  EXPECT_FALSE(io::read_ansur_csv(test::scratch_dir("ansur") / "missing.csv").ok());
}

}  // namespace anatomirror::synth
