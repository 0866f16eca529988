#include "anatomirror/io/ansur.hpp"

#include <algorithm>
#include <cctype>
#include <set>

#include "io/text.hpp"

namespace anatomirror::io {
namespace {

namespace fs = std::filesystem;

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// Numeric columns of the table that are not body lengths in mm.
const std::set<std::string>& not_lengths() {
  static const std::set<std::string> s = {"subjectid", "weightkg", "heightin", "weightlbs", "age",
                                          "subjectnumericrace", "dodrace"};
  return s;
}

}  // namespace

Result<std::vector<AnsurSubject>> read_ansur_csv(const fs::path& file) {
  return detail::guarded(file, [&]() -> Result<std::vector<AnsurSubject>> {
    auto text = detail::read_file(file);
    if (!text) return text.error();
    const std::vector<detail::Line> lines = detail::split_lines(*text);
    if (lines.empty() || detail::is_blank(lines[0].text)) {
      detail::fail(file, 1, "file is empty", "no header", "an ANSUR II header row");
    }
    const std::vector<std::string_view> header = detail::split_on(lines[0].text, ',');
    std::vector<std::string> names;
    for (auto h : header) names.push_back(lower(h));
    const auto gender_it = std::find(names.begin(), names.end(), "gender");
    if (std::find(names.begin(), names.end(), "stature") == names.end() || gender_it == names.end()) {
      detail::fail(file, 1, "header lacks the stature or Gender column", detail::quote(lines[0].text),
                   "ANSUR II column names");
    }
    const size_t gender_col = static_cast<size_t>(gender_it - names.begin());
    // Dimension columns: lower-case names made of letters only that are not demographics;
    // the demographic text columns (Date, Installation, …) are told apart by their content.
    std::vector<bool> numeric(names.size(), true);
    std::vector<std::vector<std::string_view>> rows;
    for (size_t i = 1; i < lines.size(); ++i) {
      if (detail::is_blank(lines[i].text)) continue;
      std::vector<std::string_view> f = detail::split_on(lines[i].text, ',');
      if (f.size() != header.size()) {
        detail::fail(file, lines[i].number, "wrong number of fields", std::to_string(f.size()),
                     std::to_string(header.size()) + " as in the header");
      }
      for (size_t c = 0; c < f.size(); ++c) {
        if (numeric[c] && !detail::parse_integral(f[c])) numeric[c] = false;
      }
      rows.push_back(std::move(f));
    }
    if (rows.empty()) detail::fail(file, 2, "no subject rows", "only a header", "one row per subject");
    const size_t stature_col = static_cast<size_t>(std::find(names.begin(), names.end(), "stature") - names.begin());
    if (!numeric[stature_col]) {
      // Find the row that breaks it, for the message.
      for (size_t r = 0; r < rows.size(); ++r) {
        if (!detail::parse_integral(rows[r][stature_col])) {
          detail::fail(file, lines[r + 1].number, "stature is not an integer in mm", detail::quote(rows[r][stature_col]),
                       "an integer");
        }
      }
    }
    std::vector<AnsurSubject> out;
    out.reserve(rows.size());
    int line_index = 0;
    for (const auto& f : rows) {
      ++line_index;
      AnsurSubject s;
      s.gender = std::string(f[gender_col]);
      for (size_t c = 0; c < f.size(); ++c) {
        if (!numeric[c] || not_lengths().count(names[c])) continue;
        const double mm = static_cast<double>(*detail::parse_integral(f[c]));
        if (!(mm >= 0 && mm <= 3000)) {
          detail::fail(file, lines[line_index].number, names[c] + " is not a plausible body dimension",
                       detail::format_brief(mm) + " mm", "0 to 3000 mm");
        }
        s.dimension_m[names[c]] = mm * 1e-3;
      }
      out.push_back(std::move(s));
    }
    return out;
  });
}

}  // namespace anatomirror::io
