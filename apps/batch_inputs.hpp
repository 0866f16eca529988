#pragma once
// The inputs of a batch (`track` and `run` with --out-dir): several files or folders, a folder
// that is not a recording standing for its inputs, each with a unique output base name.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "anatomirror/io/readers.hpp"

namespace anatomirror::apps {

namespace batch_fs = std::filesystem;

struct BatchItem {
  std::string input;  // as given to open_input
  std::string name;   // output base name: <name>.tracked.json, <name>.report.json
  std::string error;  // set when the argument itself is unusable (an empty folder)
};

inline std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// An entry of a folder given to batch mode: a recording folder (manifest.json), an NTU
// .skeleton, a .bvh, or a .csv that starts like an Azure Kinect body-tracking file.
inline bool is_input(const batch_fs::directory_entry& e) {
  std::error_code ec;
  if (e.is_directory(ec)) return batch_fs::is_regular_file(e.path() / "manifest.json", ec);
  const std::string ext = lower(e.path().extension().string());
  if (ext == ".skeleton" || ext == ".bvh") return true;
  if (ext != ".csv") return false;
  auto f = io::detect_format(e.path());
  return f && *f == io::StreamFormat::AzureKinectCsv;
}

// The arguments as a list of inputs: a folder that is not a recording stands for its inputs
// (not recursive), sorted by name. Names: the file's stem or the folder's name; where two
// collide, the whole file name, then a counter.
inline std::vector<BatchItem> expand_inputs(const std::vector<std::string>& args) {
  std::vector<BatchItem> items;
  for (const std::string& arg : args) {
    std::error_code ec;
    const batch_fs::path p(arg);
    if (batch_fs::is_directory(p, ec) && !batch_fs::is_regular_file(p / "manifest.json", ec)) {
      std::vector<batch_fs::path> found;
      for (const auto& e : batch_fs::directory_iterator(p, ec)) {
        if (is_input(e)) found.push_back(e.path());
      }
      std::sort(found.begin(), found.end());
      if (found.empty()) {
        items.push_back({arg, p.filename().empty() ? p.parent_path().filename().string() : p.filename().string(),
                         arg + ": no recordings or skeleton files (.skeleton, .bvh, Azure Kinect .csv) in this folder"});
      }
      for (const batch_fs::path& f : found) items.push_back({f.string(), "", ""});
      continue;
    }
    items.push_back({arg, "", ""});
  }
  auto base = [](const std::string& input, bool whole) {
    batch_fs::path p(input);
    if (p.filename().empty()) p = p.parent_path();
    std::string n = whole || batch_fs::is_directory(p) ? p.filename().string() : p.stem().string();
    for (char& c : n) {  // builtin:seed=3;… and other odd characters
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_')) c = '_';
    }
    return n.empty() ? std::string("input") : n;
  };
  std::map<std::string, int> uses;
  for (auto& it : items) {
    if (it.name.empty()) it.name = base(it.input, false);
    ++uses[it.name];
  }
  std::map<std::string, int> taken;
  for (auto& it : items) {
    if (uses[it.name] > 1) it.name = base(it.input, true);
    const int k = ++taken[it.name];
    if (k > 1) it.name += "-" + std::to_string(k);
  }
  return items;
}

}  // namespace anatomirror::apps
