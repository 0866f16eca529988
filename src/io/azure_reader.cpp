// Azure Kinect body-tracking CSV reader (the PyMoCapViewer export, see
// ../shared/data/azure_kinect_vicon/README.md): `;`-separated, a header
// `timestamp;body_idx;NAME (c);NAME (x);NAME (y);NAME (z);…` over the 32 joints of
// `k4abt_joint_id_t`, then one row per body per frame. Columns are found by name.
//
// Frames, units and the 32 → 25 joint mapping: io/azure_joints.hpp (shared with the offline
// processor's JSON reader, k4abt_json.cpp). Azure orientations (a separate file) are not read:
// identity.
//
// Confidence (k4abt_joint_confidence_level_t): 0 NONE → NotTracked, 1 LOW (predicted,
// occluded) → Inferred, 2 MEDIUM → Tracked; 3 HIGH is reserved by the SDK and read as Tracked.

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "anatomirror/io/readers.hpp"
#include "io/azure_joints.hpp"
#include "io/text.hpp"

namespace anatomirror::io {
namespace {
namespace fs = std::filesystem;
using core::JointId;
using detail::Record;

constexpr double kMmToM = 1e-3;
using detail::AzureJoint;
using detail::AzureSource;
using detail::kAzureMapping;

// Columns of one Azure joint in the header.
struct JointColumns {
  std::string_view name;
  std::size_t c = 0, x = 0, y = 0, z = 0;
};

core::TrackingState state_from_confidence(std::int64_t c) {
  return c == 0   ? core::TrackingState::NotTracked
         : c == 1 ? core::TrackingState::Inferred
                  : core::TrackingState::Tracked;
}

class AzureParser {
 public:
  AzureParser(fs::path file, std::string_view text)
      : file_(std::move(file)), lines_(detail::split_lines(text)) {}

  core::BodyStream parse() {
    auto first = std::find_if(lines_.begin(), lines_.end(),
                              [](const detail::Line& l) { return !detail::is_blank(l.text); });
    if (first == lines_.end()) {
      detail::fail(file_, 1, "file is empty", lines_.empty() ? "0 bytes" : "only whitespace",
                   "a header line 'timestamp;body_idx;PELVIS (c);PELVIS (x);...'");
    }
    parse_header(*first);

    core::BodyStream stream;
    stream.source = file_.string() + " (Azure Kinect body tracking CSV)";
    int previous_line = 0;
    for (auto it = first + 1; it != lines_.end(); ++it) {
      if (detail::is_blank(it->text)) continue;
      Record row{it->number, detail::split_on(it->text, ';')};
      if (row.fields.size() != header_size_) {
        detail::fail(file_, row.line, "wrong number of columns", std::to_string(row.fields.size()),
                     std::to_string(header_size_) + " as in the header on line " +
                         std::to_string(header_line_));
      }
      const std::int64_t t = detail::integer_field(file_, row, timestamp_col_, "timestamp");
      const std::int64_t idx = detail::integer_field(file_, row, body_idx_col_, "body_idx");
      if (idx < 0) {
        detail::fail(file_, row.line, "body_idx is negative", std::to_string(idx), "0 or more");
      }
      const auto id = static_cast<std::uint64_t>(idx);
      if (stream.frames.empty() || t > stream.frames.back().timestamp_us) {
        stream.frames.push_back(core::BodyFrame{t, {}});
      } else if (t < stream.frames.back().timestamp_us) {
        detail::fail(file_, row.line, "timestamp does not increase", std::to_string(t),
                     "at least " + std::to_string(stream.frames.back().timestamp_us) + " (line " +
                         std::to_string(previous_line) + ")");
      } else {
        // Same timestamp: another body in the same frame.
        for (const core::Body& other : stream.frames.back().bodies) {
          if (other.id == id) {
            detail::fail(file_, row.line, "body_idx repeats within one timestamp",
                         std::to_string(idx), "one row per body per timestamp");
          }
        }
      }
      stream.frames.back().bodies.push_back(parse_body(row, id));
      previous_line = row.line;
    }
    stream.nominal_fps = detail::azure_nominal_fps(stream.frames);
    return stream;
  }

 private:
  void parse_header(const detail::Line& line) {
    header_line_ = line.number;
    const std::vector<std::string_view> names = detail::split_on(line.text, ';');
    header_size_ = names.size();
    std::unordered_map<std::string_view, std::size_t> column;
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (names[i].empty()) continue;
      if (!column.emplace(names[i], i).second) {
        detail::fail(file_, line.number, "column name appears twice in the header",
                     detail::quote(names[i]), "each column once");
      }
    }
    auto find = [&](const std::string& name) {
      auto it = column.find(name);
      if (it == column.end()) {
        detail::fail(file_, line.number, "header lacks column " + detail::quote(name),
                     std::to_string(names.size()) + " columns starting " + detail::quote(line.text),
                     "'timestamp;body_idx;' then 'NAME (c);NAME (x);NAME (y);NAME (z)' per joint");
      }
      return it->second;
    };
    // The orientation export has the same layout with quaternion columns; say so plainly.
    if (column.count("PELVIS (w)") > 0 && column.count("PELVIS (c)") == 0) {
      detail::fail(file_, line.number,
                   "this is an Azure Kinect orientation file, not a position file",
                   "columns 'PELVIS (w)', 'PELVIS (x)', ...",
                   "'PELVIS (c)', 'PELVIS (x)', ...: read the positions CSV beside it");
    }
    timestamp_col_ = find("timestamp");
    body_idx_col_ = find("body_idx");
    for (const AzureSource& m : kAzureMapping) {
      for (std::string_view name : {m.a, m.b}) {
        if (name.empty() || slot_.count(name) > 0) continue;
        const std::string n(name);
        slot_.emplace(name, joints_.size());
        joints_.push_back(JointColumns{name, find(n + " (c)"), find(n + " (x)"), find(n + " (y)"),
                                       find(n + " (z)")});
      }
    }
  }

  core::Body parse_body(const Record& row, std::uint64_t id) {
    std::vector<AzureJoint> azure(joints_.size());
    for (std::size_t k = 0; k < joints_.size(); ++k) {
      const JointColumns& col = joints_[k];
      const std::string name(col.name);
      const std::int64_t c = detail::integer_field(file_, row, col.c, name + " (c)");
      if (c < 0 || c > 3) {
        detail::fail(file_, row.line, name + " (c) is not a confidence level", std::to_string(c),
                     "0 (none), 1 (low), 2 (medium) or 3 (high)");
      }
      azure[k].state = state_from_confidence(c);
      azure[k].p_A = Eigen::Vector3d(detail::finite_field(file_, row, col.x, name + " (x)"),
                                     detail::finite_field(file_, row, col.y, name + " (y)"),
                                     detail::finite_field(file_, row, col.z, name + " (z)"));
      if (auto bad = detail::check_position(azure[k].p_A, azure[k].state, kMmToM, "mm")) {
        detail::fail(file_, row.line, name + " " + bad->what, bad->got, bad->expected);
      }
    }
    return detail::azure_body(id, [&](std::string_view name) -> const AzureJoint& {
      return azure[slot_.at(name)];
    });
  }

  fs::path file_;
  std::vector<detail::Line> lines_;
  int header_line_ = 1;
  std::size_t header_size_ = 0;
  std::size_t timestamp_col_ = 0;
  std::size_t body_idx_col_ = 0;
  std::vector<JointColumns> joints_;                        // the Azure joints the mapping uses
  std::unordered_map<std::string_view, std::size_t> slot_;  // Azure name → index in joints_
};

}  // namespace

Result<core::BodyStream> read_azure_kinect_csv(const fs::path& file) {
  return detail::guarded(file, [&]() -> Result<core::BodyStream> {
    Result<std::string> text = detail::read_file(file);
    if (!text) return text.error();
    return AzureParser(file, *text).parse();
  });
}

}  // namespace anatomirror::io
