#pragma once
/// \file
/// Private helpers shared by the text readers (NTU, Azure Kinect CSV, recording): reading a
/// file whole, splitting it into numbered lines, strict number parsing, the one-line error
/// format "<file>:<line>: <what> (got <value>, expected <constraint>)", and the plausibility
/// checks every body reader applies to joint data.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <new>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/result.hpp"

namespace anatomirror::io::detail {

/// One line of a text file: its 1-based number and its content without the line ending.
struct Line {
  int number = 0;
  std::string_view text;
};

/// Reads a whole file as bytes. Errors: "<file>: no such file or directory", "<file>: cannot
/// open (…)", "<file>: is a directory".
Result<std::string> read_file(const std::filesystem::path& file);

/// Splits text into lines at LF; a CR before the LF (CRLF files) is dropped. A final line
/// without a line ending counts; an empty text has no lines. A leading UTF-8 byte-order
/// mark is removed. The views point into `text`.
std::vector<Line> split_lines(std::string_view text);

/// True when the line holds only spaces, tabs or stray CRs.
bool is_blank(std::string_view line);

/// Fields separated by runs of spaces or tabs (leading and trailing ones ignored).
std::vector<std::string_view> split_whitespace(std::string_view line);

/// Fields separated by `sep`, each trimmed of surrounding spaces and tabs. "a;;b" has an
/// empty middle field; "" has one empty field.
std::vector<std::string_view> split_on(std::string_view line, char sep);

/// A decimal number (optional sign, digits, point, exponent, or nan/inf) that spans the
/// whole token; nullopt when the token is not a number. Out-of-range magnitudes give ±inf
/// (so callers report them as not finite). Locale-independent.
std::optional<double> parse_double(std::string_view token);

/// A decimal integer spanning the whole token; nullopt when it is not one or overflows.
std::optional<std::int64_t> parse_int(std::string_view token);
/// An unsigned decimal integer spanning the whole token (for 64-bit tracking ids).
std::optional<std::uint64_t> parse_uint(std::string_view token);
/// An integer written as such ("2") or as an integral decimal ("2.0"), within ±2^53.
std::optional<std::int64_t> parse_integral(std::string_view token);

/// A token made safe for a one-line message: quoted, non-printable bytes as \xNN,
/// cut to 40 characters with "…" after.
std::string quote(std::string_view token);

/// Shortest text that reads back to exactly `v` (std::to_chars).
std::string format_double(double v);
/// `v` with 6 significant digits, for messages.
std::string format_brief(double v);

/// The house error: "<file>:<line>: <what> (got <got>, expected <expected>)".
Error line_error(const std::filesystem::path& file, int line, std::string_view what,
                 std::string_view got, std::string_view expected);

/// Tracking state from its SDK code 0, 1, 2; nullopt for anything else.
std::optional<core::TrackingState> tracking_state_from_code(std::int64_t code);

/// Largest plausible |x|, |y| and z of a joint, m: the Kinect v2 depth range ends at 4.5 m
/// and body tracking at about 8 m, so 10 m only rejects garbage.
inline constexpr double kMaxCoordinate_m = 10.0;

/// What was wrong with a value, in the pieces line_error wants.
struct Violation {
  std::string what, got, expected;
};

/// Checks a joint position `p` as written in a file: `unit_in_m` metres per file unit
/// (`unit_name`, e.g. "mm", is quoted in messages), z along the sensor axis. Tracked and
/// inferred joints must lie in front of the sensor (0 < z ≤ 10 m); a not-tracked joint may
/// sit at z = 0 (the SDK writes zeros for joints it has no estimate for). |x|, |y| ≤ 10 m
/// always; these checks are sign-symmetric, so Azure's +y-down values check the same as
/// Kinect v2's +y-up ones. nullopt when plausible.
std::optional<Violation> check_position(const Eigen::Vector3d& p, core::TrackingState state,
                                        double unit_in_m, std::string_view unit_name);

/// A unit quaternion tolerance: |q| must lie within 1 ± this (files carry 7 digits).
inline constexpr double kUnitQuaternionTolerance = 1e-2;

/// Orientation from w, x, y, z as written in a file: all zeros → identity (the Kinect SDK
/// writes zeros for leaf joints), otherwise normalised. nullopt when |q| is not within
/// kUnitQuaternionTolerance of 1 (the norm is then in `norm`).
std::optional<Eigen::Quaterniond> quaternion_from_wxyz(double w, double x, double y, double z,
                                                       double& norm);

/// A reader's failure on its input. Thrown only inside a reader's own .cpp and caught by
/// `guarded` at its public function, so no exception leaves the library; it keeps the
/// parsers linear (a failed check is one line, not an early-return ladder).
struct ParseError {
  Error error;
};

/// Throws ParseError with line_error's message.
[[noreturn]] void fail(const std::filesystem::path& file, int line, std::string_view what,
                       std::string_view got, std::string_view expected);

/// A record of a text file: the fields of one line and where it came from.
struct Record {
  int line = 0;
  std::vector<std::string_view> fields;
};

/// A finite number from field `i` of `rec`; fails naming `what` (e.g. "frame 3, body 0,
/// Head x") when the field is not a number or not finite.
double finite_field(const std::filesystem::path& file, const Record& rec, std::size_t i,
                    std::string_view what);
/// An integer (written "2" or "2.0") from field `i` of `rec`; fails naming `what`.
std::int64_t integer_field(const std::filesystem::path& file, const Record& rec, std::size_t i,
                           std::string_view what);
/// A tracking state code 0, 1 or 2 from field `i` of `rec`; fails naming `what`.
core::TrackingState state_field(const std::filesystem::path& file, const Record& rec, std::size_t i,
                                std::string_view what);

/// Runs a reader body, turning ParseError and any other exception (bad_alloc, a library's
/// own) into an Error naming `file`: the edge where nothing is thrown past.
template <typename F>
auto guarded(const std::filesystem::path& file, F&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const ParseError& e) {
    return e.error;
  } catch (const std::bad_alloc&) {
    return make_error(file.string(), ": out of memory while reading");
  } catch (const std::exception& e) {
    return make_error(file.string(), ": unexpected error while reading: ", e.what());
  } catch (...) {
    return make_error(file.string(), ": unexpected error while reading");
  }
}

}  // namespace anatomirror::io::detail
