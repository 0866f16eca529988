#include "io/text.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <system_error>

namespace anatomirror::io::detail {
namespace fs = std::filesystem;

namespace {

// Larger inputs are not body-tracking text; refusing them keeps a wrong path from
// exhausting memory.
constexpr std::uintmax_t kMaxFileBytes = std::uintmax_t{1} << 30;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

}  // namespace

std::string format_brief(double v) {
  std::array<char, 64> buf{};
  auto [end, ec] =
      std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::general, 6);
  if (ec != std::errc{}) return "?";
  return std::string(buf.data(), end);
}

Result<std::string> read_file(const fs::path& file) {
  std::error_code ec;
  const fs::file_status st = fs::status(file, ec);
  if (!fs::exists(st)) return make_error(file.string(), ": no such file or directory");
  if (fs::is_directory(st)) return make_error(file.string(), ": is a directory, expected a file");
  const std::uintmax_t size = fs::file_size(file, ec);
  if (!ec && size > kMaxFileBytes) {
    return make_error(file.string(), ": file too large (got ", std::to_string(size),
                      " bytes, expected at most ", std::to_string(kMaxFileBytes), ")");
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) return make_error(file.string(), ": cannot open for reading");
  std::string text;
  if (!ec) text.reserve(static_cast<std::size_t>(size));
  text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (in.bad()) return make_error(file.string(), ": read error");
  return text;
}

std::vector<Line> split_lines(std::string_view text) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  std::vector<Line> lines;
  int number = 1;
  while (!text.empty()) {
    const std::size_t lf = text.find('\n');
    std::string_view line = text.substr(0, lf);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(Line{number++, line});
    if (lf == std::string_view::npos) break;
    text.remove_prefix(lf + 1);
  }
  return lines;
}

bool is_blank(std::string_view line) { return trim(line).empty(); }

std::vector<std::string_view> split_whitespace(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

std::vector<std::string_view> split_on(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  while (true) {
    const std::size_t at = line.find(sep);
    out.push_back(trim(line.substr(0, at)));
    if (at == std::string_view::npos) break;
    line.remove_prefix(at + 1);
  }
  return out;
}

std::optional<double> parse_double(std::string_view token) {
  // from_chars rejects a leading '+'; files written by C# and MATLAB never have one, but
  // hand-edited ones may.
  if (token.size() > 1 && token.front() == '+' && token[1] != '-' && token[1] != '+') {
    token.remove_prefix(1);
  }
  if (token.empty()) return std::nullopt;
  double v = 0;
  const char* first = token.data();
  const char* last = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(first, last, v, std::chars_format::general);
  if (ptr != last) return std::nullopt;
  if (ec == std::errc::result_out_of_range) {
    // Overflow or underflow: strtod tells which (±HUGE_VAL or a tiny value).
    const std::string copy(token);
    return std::strtod(copy.c_str(), nullptr);
  }
  if (ec != std::errc{}) return std::nullopt;
  return v;
}

std::optional<std::int64_t> parse_int(std::string_view token) {
  if (token.size() > 1 && token.front() == '+' && token[1] != '-') token.remove_prefix(1);
  if (token.empty()) return std::nullopt;
  std::int64_t v = 0;
  auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  if (ec != std::errc{} || ptr != token.data() + token.size()) return std::nullopt;
  return v;
}

std::optional<std::uint64_t> parse_uint(std::string_view token) {
  if (token.size() > 1 && token.front() == '+') token.remove_prefix(1);
  if (token.empty() || token.front() == '-') return std::nullopt;
  std::uint64_t v = 0;
  auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  if (ec != std::errc{} || ptr != token.data() + token.size()) return std::nullopt;
  return v;
}

std::optional<std::int64_t> parse_integral(std::string_view token) {
  if (auto i = parse_int(token)) return i;
  const std::optional<double> d = parse_double(token);
  constexpr double kMaxExact = 9007199254740992.0;  // 2^53
  if (!d || !std::isfinite(*d) || std::abs(*d) > kMaxExact || std::floor(*d) != *d) {
    return std::nullopt;
  }
  return static_cast<std::int64_t>(*d);
}

std::string quote(std::string_view token) {
  constexpr std::size_t kMaxShown = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < token.size() && i < kMaxShown; ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7F && c != '\'') {
      out += static_cast<char>(c);
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", c);
      out += buf;
    }
  }
  if (token.size() > kMaxShown) out += "...";
  out += "'";
  return out;
}

std::string format_double(double v) {
  std::array<char, 64> buf{};
  auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  if (ec != std::errc{}) return "nan";
  return std::string(buf.data(), end);
}

Error line_error(const fs::path& file, int line, std::string_view what, std::string_view got,
                 std::string_view expected) {
  std::string s = file.string();
  s += ':';
  s += std::to_string(line);
  s += ": ";
  s += what;
  s += " (got ";
  s += got;
  s += ", expected ";
  s += expected;
  s += ')';
  // Messages are one line whatever the input held.
  for (char& c : s) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return Error{std::move(s)};
}

std::optional<core::TrackingState> tracking_state_from_code(std::int64_t code) {
  switch (code) {
    case 0:
      return core::TrackingState::NotTracked;
    case 1:
      return core::TrackingState::Inferred;
    case 2:
      return core::TrackingState::Tracked;
    default:
      return std::nullopt;
  }
}

std::optional<Violation> check_position(const Eigen::Vector3d& p, core::TrackingState state,
                                        double unit_in_m, std::string_view unit_name) {
  const double limit = kMaxCoordinate_m / unit_in_m;
  // Built with append: GCC 12 warns falsely (-Wrestrict, bug 105329) on "literal" + string.
  std::string unit(" ");
  unit += unit_name;
  std::string range("|value| <= ");
  range += format_brief(limit) + unit;
  static constexpr std::array<const char*, 2> kAxis = {"x", "y"};
  for (int k = 0; k < 2; ++k) {
    if (!(std::abs(p[k]) <= limit)) {
      return Violation{std::string(kAxis[k]) + " is out of range", format_brief(p[k]) + unit,
                       range};
    }
  }
  const double z = p.z();
  const bool may_be_zero = state == core::TrackingState::NotTracked;
  const bool in_front = may_be_zero ? z >= 0 : z > 0;
  if (!in_front || !(z <= limit)) {
    std::string expected(may_be_zero ? "0 <= z <= " : "0 < z <= ");
    expected += format_brief(limit) + unit;
    if (!may_be_zero) expected += " for a tracked or inferred joint";
    return Violation{in_front ? "z is out of range" : "z is not in front of the sensor",
                     format_brief(z) + unit, expected};
  }
  return std::nullopt;
}

std::optional<Eigen::Quaterniond> quaternion_from_wxyz(double w, double x, double y, double z,
                                                       double& norm) {
  norm = std::sqrt(w * w + x * x + y * y + z * z);
  if (w == 0 && x == 0 && y == 0 && z == 0) return Eigen::Quaterniond::Identity();
  if (!(std::abs(norm - 1.0) <= kUnitQuaternionTolerance)) return std::nullopt;
  // Eigen's constructor takes (w, x, y, z); its storage order is x, y, z, w.
  return Eigen::Quaterniond(w, x, y, z).normalized();
}

void fail(const fs::path& file, int line, std::string_view what, std::string_view got,
          std::string_view expected) {
  throw ParseError{line_error(file, line, what, got, expected)};
}

double finite_field(const fs::path& file, const Record& rec, std::size_t i, std::string_view what) {
  const std::string_view token = rec.fields.at(i);
  const std::optional<double> v = parse_double(token);
  if (!v)
    fail(file, rec.line, std::string(what) + " is not a number", quote(token), "a decimal number");
  if (!std::isfinite(*v)) {
    fail(file, rec.line, std::string(what) + " is not finite", quote(token), "a finite number");
  }
  return *v;
}

std::int64_t integer_field(const fs::path& file, const Record& rec, std::size_t i,
                           std::string_view what) {
  const std::string_view token = rec.fields.at(i);
  const std::optional<std::int64_t> v = parse_integral(token);
  if (!v)
    fail(file, rec.line, std::string(what) + " is not an integer", quote(token), "an integer");
  return *v;
}

core::TrackingState state_field(const fs::path& file, const Record& rec, std::size_t i,
                                std::string_view what) {
  const std::int64_t code = integer_field(file, rec, i, what);
  const std::optional<core::TrackingState> s = tracking_state_from_code(code);
  if (!s) {
    fail(file, rec.line, std::string(what) + " is not a tracking state", std::to_string(code),
         "0 (not tracked), 1 (inferred) or 2 (tracked)");
  }
  return *s;
}

}  // namespace anatomirror::io::detail
