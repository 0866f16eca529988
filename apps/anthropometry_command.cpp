// `anatomirror anthropometry [DIR]`: segment-length ratios from the ANSUR II tables, the
// proportions the synthetic subjects and the generic anatomy are built from.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <tuple>

#include "anatomirror/io/ansur.hpp"
#include "anatomirror/synth/anthropometry.hpp"
#include "commands.hpp"

namespace anatomirror::apps {
namespace {

int run_anthropometry(const std::string& dir) {
  namespace fs = std::filesystem;
  std::vector<synth::SegmentRatio> men, women;
  for (const auto& [file, gender, out] :
       {std::tuple{"ANSUR_II_MALE_Public.csv", "Male", &men}, std::tuple{"ANSUR_II_FEMALE_Public.csv", "Female", &women}}) {
    auto subjects = io::read_ansur_csv(fs::path(dir) / file);
    if (!subjects) {
      std::cerr << "anatomirror anthropometry: error: " << subjects.error().message << "\n";
      return 1;
    }
    auto r = synth::segment_ratios(*subjects, gender);
    if (!r) {
      std::cerr << "anatomirror anthropometry: error: " << (fs::path(dir) / file).string() << ": " << r.error().message << "\n";
      return 1;
    }
    *out = *r;
  }
  std::printf("| segment / stature | ANSUR II dimensions | men (n %d) | women (n %d) |\n|---|---|---|---|\n",
              men.empty() ? 0 : men[0].n, women.empty() ? 0 : women[0].n);
  for (size_t i = 0; i < men.size(); ++i) {
    std::printf("| %s | %s | %.3f ± %.3f | %.3f ± %.3f |\n", men[i].name.c_str(), men[i].definition.c_str(), men[i].mean,
                men[i].sd, women[i].mean, women[i].sd);
  }
  return 0;
}

}  // namespace

void register_anthropometry(CLI::App& app, int* exit_code) {
  auto dir = std::make_shared<std::string>("../shared/data/ansur2");
  CLI::App* cmd = app.add_subcommand("anthropometry", "Segment-length ratios (fraction of stature) from ANSUR II");
  cmd->add_option("dir", *dir, "folder with ANSUR_II_MALE_Public.csv and ANSUR_II_FEMALE_Public.csv");
  cmd->callback([dir, exit_code]() { *exit_code = run_anthropometry(*dir); });
}

}  // namespace anatomirror::apps
