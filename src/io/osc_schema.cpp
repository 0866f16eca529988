// OSC decoding and encoding (liblo) and the pure parser of the three skeleton schemas
// (include/anatomirror/io/osc.hpp, docs/formats.md "OSC skeleton streams"). No socket here:
// the parser is tested and fuzzed on bytes and decoded messages alone.

#include <lo/lo.h>
#include <lo/lo_lowlevel.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "anatomirror/io/osc.hpp"

namespace anatomirror::io {
namespace {

constexpr std::size_t kMaxBundleDepth = 8;
constexpr double kMaxCoordinateM = 100.0;  // no body tracker sees farther; larger is garbage

std::uint32_t read_be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | std::uint32_t{p[3]};
}

// One message at `data` (validated by liblo) appended to `out`.
Status decode_message(const std::uint8_t* data, std::size_t size, std::size_t offset, int bundle,
                      std::vector<OscMessage>& out) {
  auto where = [&](std::string_view what) {
    return make_error("OSC packet: message at byte ", std::to_string(offset), " (", std::to_string(size),
                      " bytes) ", what);
  };
  if (size < 8 || size % 4 != 0) return where("is not a whole number of 4-byte words of at least 8 bytes");
  // liblo swaps the arguments' byte order in its own copy; ours stays as received.
  std::vector<std::uint8_t> copy(data, data + size);
  int result = 0;
  lo_message m = lo_message_deserialise(copy.data(), copy.size(), &result);
  if (m == nullptr) {
    return where("is not valid OSC (liblo error " + std::to_string(result) +
                 ": bad address, type tags or argument sizes)");
  }
  OscMessage msg;
  msg.bundle = bundle;
  // The address: a NUL-terminated string at the start, checked by lo_message_deserialise.
  const char* path = reinterpret_cast<const char*>(data);
  msg.address.assign(path, strnlen(path, size));
  const char* types = lo_message_get_types(m);
  msg.types = types != nullptr ? types : "";
  const int argc = lo_message_get_argc(m);
  lo_arg** argv = lo_message_get_argv(m);
  msg.args.reserve(static_cast<std::size_t>(std::max(argc, 0)));
  for (int k = 0; k < argc && k < static_cast<int>(msg.types.size()); ++k) {
    OscArg a;
    a.type = msg.types[static_cast<std::size_t>(k)];
    // OSC aligns arguments to 4 bytes only: read them by copy, never through lo_arg's 8-byte
    // members (a misaligned load, UBSan's "member access within misaligned address").
    const auto* v = reinterpret_cast<const unsigned char*>(argv[k]);
    auto load = [v](auto& x, std::size_t at = 0) { std::memcpy(&x, v + at, sizeof x); };
    switch (a.type) {
      case LO_INT32: { std::int32_t x; load(x); a.i = x; break; }
      case LO_INT64: { std::int64_t x; load(x); a.i = x; break; }
      case LO_FLOAT: { float x; load(x); a.f = x; break; }
      case LO_DOUBLE: { double x; load(x); a.f = x; break; }
      case LO_STRING:
      case LO_SYMBOL: a.s = reinterpret_cast<const char*>(v); break;
      case LO_CHAR: { unsigned char x; load(x); a.i = x; break; }
      case LO_BLOB: {
        std::int32_t size32 = 0;
        load(size32);
        const auto n = static_cast<std::size_t>(std::max<std::int32_t>(size32, 0));
        a.s.assign(reinterpret_cast<const char*>(v + sizeof(std::int32_t)), n);
        break;
      }
      default: break;  // T F N I carry no value; t and m are kept as their tag only
    }
    msg.args.push_back(std::move(a));
  }
  lo_message_free(m);
  out.push_back(std::move(msg));
  return {};
}

Status decode_element(const std::uint8_t* data, std::size_t size, std::size_t offset, std::size_t depth,
                      int bundle, int& next_bundle, std::vector<OscMessage>& out) {
  static constexpr char kBundle[8] = {'#', 'b', 'u', 'n', 'd', 'l', 'e', '\0'};
  if (size >= 1 && data[0] == '#') {
    if (size < 16 || std::memcmp(data, kBundle, 8) != 0) {
      return make_error("OSC packet: element at byte ", std::to_string(offset),
                        " starts with '#' but is not a bundle (expected \"#bundle\\0\" and an 8-byte time tag)");
    }
    if (depth >= kMaxBundleDepth) {
      return make_error("OSC packet: bundle at byte ", std::to_string(offset), " is nested ",
                        std::to_string(depth + 1), " deep (expected at most ", std::to_string(kMaxBundleDepth), ")");
    }
    if (depth == 0) bundle = ++next_bundle;
    std::size_t at = 16;
    while (at < size) {
      if (size - at < 4) {
        return make_error("OSC packet: bundle element size at byte ", std::to_string(offset + at),
                          " is cut off (", std::to_string(size - at), " bytes left, expected 4)");
      }
      const std::uint32_t n = read_be32(data + at);
      at += 4;
      if (n == 0 || n % 4 != 0 || n > size - at) {
        return make_error("OSC packet: bundle element at byte ", std::to_string(offset + at), " has size ",
                          std::to_string(n), " (expected a positive multiple of 4, at most the ",
                          std::to_string(size - at), " bytes left)");
      }
      if (Status s = decode_element(data + at, n, offset + at, depth + 1, bundle, next_bundle, out); !s) return s;
      at += n;
    }
    return {};
  }
  if (size >= 1 && data[0] == '/') return decode_message(data, size, offset, bundle, out);
  return make_error("OSC packet: element at byte ", std::to_string(offset),
                    " is neither a message nor a bundle (expected '/' or '#bundle', got ",
                    size == 0 ? std::string("0 bytes") : "byte " + std::to_string(data[0]), ")");
}

// ---- parsing ---------------------------------------------------------------------------

std::vector<std::string_view> split_address(std::string_view a) {
  std::vector<std::string_view> parts;
  std::size_t start = 1;  // after the leading '/'
  while (start <= a.size()) {
    const std::size_t slash = a.find('/', start);
    const std::size_t end = slash == std::string_view::npos ? a.size() : slash;
    parts.push_back(a.substr(start, end - start));
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  return parts;
}

std::optional<std::uint64_t> parse_u64(std::string_view s) {
  std::uint64_t v = 0;
  if (s.empty() || s.size() > 20) return std::nullopt;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size()) return std::nullopt;
  return v;
}

std::string shown(std::string_view s) {
  std::string out = "'";
  for (char c : s.substr(0, 64)) out += (c >= 32 && c < 127) ? c : '?';
  if (s.size() > 64) out += "...";
  return out + "'";
}

OscParseError invalid(const OscMessage& m, std::string what) {
  return {OscRefusal::Invalid, "OSC " + shown(m.address) + " (types " + shown(m.types) + "): " + std::move(what)};
}

bool is_number(char t) { return t == 'f' || t == 'd' || t == 'i' || t == 'h'; }
double number(const OscArg& a) { return (a.type == 'f' || a.type == 'd') ? a.f : static_cast<double>(a.i); }

// x, y, z in metres, checked finite and in range.
std::optional<std::string> check_point(const Eigen::Vector3d& p) {
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(p[k]) || std::abs(p[k]) > kMaxCoordinateM) {
      return "coordinate " + std::to_string(p[k]) + " m is not finite or beyond " +
             std::to_string(static_cast<int>(kMaxCoordinateM)) + " m";
    }
  }
  return std::nullopt;
}

std::optional<core::TrackingState> state_from_kinect(std::string_view s) {
  if (s == "Tracked") return core::TrackingState::Tracked;
  if (s == "Inferred") return core::TrackingState::Inferred;
  if (s == "NotTracked") return core::TrackingState::NotTracked;
  return std::nullopt;
}

using ParseResult = std::variant<OscEvent, OscParseError>;

// KinectV2-OSC: /bodies/{id}/joints/{JointType} fff[s], /bodies/{id}/hands/{Left|Right} ss.
ParseResult parse_kinectv2(const OscMessage& m, const std::vector<std::string_view>& parts) {
  if (parts.size() != 4) {
    return invalid(m, "expected /bodies/{bodyId}/joints/{JointType} or /bodies/{bodyId}/hands/{Left|Right}");
  }
  const auto id = parse_u64(parts[1]);
  if (!id) return invalid(m, "body id " + shown(parts[1]) + " is not a decimal number (expected the TrackingId)");
  if (parts[2] == "hands") {
    if (parts[3] != "Left" && parts[3] != "Right") return invalid(m, "hand " + shown(parts[3]) + ", expected Left or Right");
    if (m.types != "ss") return invalid(m, "expected ss (handState, handConfidence)");
    return OscEvent{OscIgnoredEvent{}};
  }
  if (parts[2] != "joints") return invalid(m, shown(parts[2]) + " after the body id, expected joints or hands");
  const auto joint = core::joint_from_name(parts[3]);
  if (!joint) return invalid(m, "joint " + shown(parts[3]) + " is not a Kinect v2 JointType (e.g. SpineBase)");
  const bool with_state = m.types.size() == 4 && m.types[3] == 's';
  if (!(m.types.size() == 3 || with_state) || !is_number(m.types[0]) || !is_number(m.types[1]) ||
      !is_number(m.types[2])) {
    return invalid(m, "expected f x, f y, f z (m) and s trackingState");
  }
  OscJointEvent e;
  e.schema = OscSchema::KinectV2;
  e.body_id = *id;
  e.joint = *joint;
  e.p_D = {number(m.args[0]), number(m.args[1]), number(m.args[2])};
  if (auto bad = check_point(e.p_D)) return invalid(m, *bad);
  if (with_state) {
    const auto st = state_from_kinect(m.args[3].s);
    if (!st) return invalid(m, "trackingState " + shown(m.args[3].s) + ", expected Tracked, Inferred or NotTracked");
    e.state = *st;
  }
  return OscEvent{e};
}

// OSCeleton's joint names (OpenNI) on the Kinect v2 topology, as OSCeleton-KinectSDK2 maps them.
// The joint index; kNoKinectJoint for an OpenNI joint Kinect v2 has not; kNotAJoint otherwise.
constexpr int kNoKinectJoint = -1, kNotAJoint = -2;
int osceleton_joint(std::string_view name) {
  using J = core::JointId;
  static constexpr std::array<std::pair<std::string_view, J>, 22> kNames = {{
      {"head", J::Head},          {"neck", J::SpineShoulder},  {"torso", J::SpineMid},     {"waist", J::SpineBase},
      {"l_shoulder", J::ShoulderLeft}, {"l_elbow", J::ElbowLeft}, {"l_wrist", J::WristLeft}, {"l_hand", J::HandLeft},
      {"l_fingertip", J::HandTipLeft}, {"r_shoulder", J::ShoulderRight}, {"r_elbow", J::ElbowRight},
      {"r_wrist", J::WristRight}, {"r_hand", J::HandRight}, {"r_fingertip", J::HandTipRight},
      {"l_hip", J::HipLeft},      {"l_knee", J::KneeLeft},     {"l_ankle", J::AnkleLeft},  {"l_foot", J::FootLeft},
      {"r_hip", J::HipRight},     {"r_knee", J::KneeRight},    {"r_ankle", J::AnkleRight}, {"r_foot", J::FootRight},
  }};
  for (const auto& [n, j] : kNames) {
    if (n == name) return core::index(j);
  }
  if (name == "l_collar" || name == "r_collar" || name == "l_finger" || name == "r_finger") {
    return kNoKinectJoint;  // accepted, unused
  }
  return kNotAJoint;
}

ParseResult osceleton_event(const OscMessage& m, std::string_view name, std::uint64_t id, const Eigen::Vector3d& p_D,
                            core::TrackingState state) {
  const int joint = osceleton_joint(name);
  if (joint == kNotAJoint) return invalid(m, "joint " + shown(name) + " is not an OSCeleton joint (e.g. head, l_shoulder)");
  if (joint == kNoKinectJoint) return OscEvent{OscIgnoredEvent{}};
  if (auto bad = check_point(p_D)) return invalid(m, *bad);
  OscJointEvent e;
  e.schema = OscSchema::OSCeleton;
  e.body_id = id;
  e.joint = core::joint_at(joint);
  e.p_D = p_D;
  e.state = state;
  return OscEvent{e};
}

// OSCeleton's default normalisation of OpenNI's real-world millimetres, inverted:
// x' = (1280 - X)/2560, y' = (1280 - Y)/2560, z' = Z·7.8125/10000.
Eigen::Vector3d from_osceleton_normalised(double x, double y, double z) {
  return {(1280.0 - 2560.0 * x) * 1e-3, (1280.0 - 2560.0 * y) * 1e-3, z * 1280.0 * 1e-3};
}

ParseResult parse_osceleton(const OscMessage& m, const std::vector<std::string_view>& parts) {
  const std::string_view head = parts[0];
  if (head == "new_user" || head == "new_skel" || head == "lost_user") {
    if (parts.size() != 1 || m.types != "i") return invalid(m, "expected i (user id)");
    return OscEvent{OscIgnoredEvent{}};
  }
  if (head == "osceleton2") {
    if (parts.size() != 2 || parts[1] != "joint") return invalid(m, "expected /osceleton2/joint");
    if (m.types != "siiffffd" && m.types != "siifffff") {
      return invalid(m, "expected siiffffd (name, sensor, user, x, y, z in cm, confidence, time in ms)");
    }
    const double c = m.args[6].f;
    if (!std::isfinite(c) || c < 0 || c > 1) return invalid(m, "confidence " + std::to_string(c) + ", expected 0 to 1");
    const auto state = c >= 0.75 ? core::TrackingState::Tracked
                                 : c >= 0.3 ? core::TrackingState::Inferred : core::TrackingState::NotTracked;
    const std::uint64_t id = (static_cast<std::uint64_t>(static_cast<std::uint32_t>(m.args[1].i)) << 32) |
                             static_cast<std::uint32_t>(m.args[2].i);
    // Centimetres with y inverted (OpenNI's convention, the fork's README).
    return osceleton_event(m, m.args[0].s, id, {m.args[3].f * 1e-2, -m.args[4].f * 1e-2, m.args[5].f * 1e-2}, state);
  }
  // head == "joint"
  if (parts.size() == 3) {  // Quartz Composer mode: /joint/{name}/{user} fff
    const auto id = parse_u64(parts[2]);
    if (!id) return invalid(m, "user " + shown(parts[2]) + " is not a number (expected /joint/{name}/{user})");
    if (m.types != "fff") return invalid(m, "expected fff (normalised x, y, z)");
    return osceleton_event(m, parts[1], *id, from_osceleton_normalised(m.args[0].f, m.args[1].f, m.args[2].f),
                           core::TrackingState::Tracked);
  }
  if (parts.size() != 1) return invalid(m, "expected /joint or /joint/{name}/{user}");
  if (m.types == "sff") return invalid(m, "OSCeleton's kitchen mode (sff) carries no user and no depth; run it without -k");
  if (m.types != "sifff") return invalid(m, "expected sifff (name, user, normalised x, y, z)");
  if (m.args[1].i < 0) return invalid(m, "user " + std::to_string(m.args[1].i) + ", expected ≥ 0");
  return osceleton_event(m, m.args[0].s, static_cast<std::uint64_t>(m.args[1].i),
                         from_osceleton_normalised(m.args[2].f, m.args[3].f, m.args[4].f), core::TrackingState::Tracked);
}

constexpr std::string_view kBodyTypesHead = "ihhhis";  // version, id, frame, timestamp, bodies, states

ParseResult parse_compact(const OscMessage& m, const std::vector<std::string_view>& parts) {
  if (parts.size() != 2) return invalid(m, "expected /anatomirror/body, /anatomirror/frame or /anatomirror/camera");
  if (m.types.empty() || m.types[0] != 'i') return invalid(m, "expected i version first");
  if (m.args[0].i != kOscCompactVersion) {
    return invalid(m, "version " + std::to_string(m.args[0].i) + ", expected " + std::to_string(kOscCompactVersion));
  }
  const std::string_view kind = parts[1];
  if (kind == "frame") {
    if (m.types != "ihhi") return invalid(m, "expected ihhi (version, frame, timestamp_us, bodies)");
    if (m.args[3].i != 0) return invalid(m, "bodies " + std::to_string(m.args[3].i) + ", expected 0 (a frame with nobody)");
    OscBodyEvent e;
    e.frame_number = m.args[1].i;
    e.timestamp_us = m.args[2].i;
    return OscEvent{e};
  }
  if (kind == "camera") {
    if (m.types != "isii" + std::string(16, 'f')) return invalid(m, "expected isii and 16 f (see docs/formats.md)");
    OscCameraEvent e;
    if (m.args[1].s == "colour") e.colour = true;
    else if (m.args[1].s != "depth") return invalid(m, "camera " + shown(m.args[1].s) + ", expected depth or colour");
    core::CameraModel& c = e.camera;
    c.width = static_cast<int>(m.args[2].i);
    c.height = static_cast<int>(m.args[3].i);
    if (c.width < 1 || c.height < 1 || c.width > 16384 || c.height > 16384) {
      return invalid(m, "image size " + std::to_string(m.args[2].i) + " x " + std::to_string(m.args[3].i) +
                            ", expected 1 to 16384 each");
    }
    c.fx = m.args[4].f, c.fy = m.args[5].f, c.cx = m.args[6].f, c.cy = m.args[7].f;
    for (int k = 0; k < 9; ++k) c.R_KD(k / 3, k % 3) = m.args[8 + static_cast<std::size_t>(k)].f;
    for (int k = 0; k < 3; ++k) c.t_KD[k] = m.args[17 + static_cast<std::size_t>(k)].f;
    for (std::size_t k = 4; k < 20; ++k) {
      if (!std::isfinite(m.args[k].f)) return invalid(m, "argument " + std::to_string(k) + " is not finite");
    }
    if (!(c.fx > 0) || !(c.fy > 0)) return invalid(m, "focal lengths must be > 0 px");
    if ((c.R_KD * c.R_KD.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3) {
      return invalid(m, "R_KD is not a rotation (R Rᵀ differs from I by more than 1e-3)");
    }
    return OscEvent{e};
  }
  if (kind != "body") return invalid(m, "unknown message " + shown(kind) + ", expected body, frame or camera");
  const std::string positions = std::string(kBodyTypesHead) + std::string(3 * core::kJointCount, 'f');
  const std::string with_rot = positions + std::string(4 * core::kJointCount, 'f');
  if (m.types != positions && m.types != with_rot) {
    return invalid(m, "expected ihhhis and 75 f (positions), optionally 100 f more (orientations wxyz)");
  }
  OscBodyEvent e;
  e.frame_number = m.args[2].i;
  e.timestamp_us = m.args[3].i;
  e.bodies_in_frame = static_cast<int>(std::clamp<std::int64_t>(m.args[4].i, -1, 1000));
  if (e.bodies_in_frame < 1 || e.bodies_in_frame > kOscMaxBodies) {
    return invalid(m, "bodies " + std::to_string(m.args[4].i) + ", expected 1 to " + std::to_string(kOscMaxBodies));
  }
  const std::string& st = m.args[5].s;
  if (st.size() != static_cast<std::size_t>(core::kJointCount)) {
    return invalid(m, "states " + shown(st) + ": " + std::to_string(st.size()) + " characters, expected 25 of T, I, N");
  }
  core::Body b;
  b.id = static_cast<std::uint64_t>(m.args[1].i);
  for (int j = 0; j < core::kJointCount; ++j) {
    core::Joint& joint = b.joints[static_cast<std::size_t>(j)];
    const char s = st[static_cast<std::size_t>(j)];
    if (s == 'T') joint.state = core::TrackingState::Tracked;
    else if (s == 'I') joint.state = core::TrackingState::Inferred;
    else if (s == 'N') joint.state = core::TrackingState::NotTracked;
    else return invalid(m, "state of " + std::string(core::joint_name(core::joint_at(j))) + " is " + shown(std::string(1, s)) + ", expected T, I or N");
    const std::size_t a = 6 + 3 * static_cast<std::size_t>(j);
    joint.p_D = {m.args[a].f, m.args[a + 1].f, m.args[a + 2].f};
    if (auto bad = check_point(joint.p_D)) return invalid(m, std::string(core::joint_name(core::joint_at(j))) + ": " + *bad);
  }
  if (m.types == with_rot) {
    for (int j = 0; j < core::kJointCount; ++j) {
      const std::size_t a = 6 + 75 + 4 * static_cast<std::size_t>(j);
      Eigen::Quaterniond q(m.args[a].f, m.args[a + 1].f, m.args[a + 2].f, m.args[a + 3].f);
      const double n = q.norm();
      if (!std::isfinite(n) || n > 2.0 || (n > 1e-9 && n < 0.5)) {
        return invalid(m, std::string(core::joint_name(core::joint_at(j))) + ": orientation of norm " + std::to_string(n) +
                              ", expected a unit quaternion (or all zero for none)");
      }
      b.joints[static_cast<std::size_t>(j)].q_DJ = n > 1e-9 ? q.normalized() : Eigen::Quaterniond::Identity();
    }
  }
  e.body = b;
  return OscEvent{e};
}

// ---- encoding --------------------------------------------------------------------------

struct LoMessage {
  lo_message m = lo_message_new();
  ~LoMessage() { lo_message_free(m); }
  LoMessage() = default;
  LoMessage(const LoMessage&) = delete;
  LoMessage& operator=(const LoMessage&) = delete;
};

std::vector<std::uint8_t> serialise(lo_message m, const char* path) {
  std::size_t size = lo_message_length(m, path);
  std::vector<std::uint8_t> out(size);
  lo_message_serialise(m, path, out.data(), &size);
  out.resize(size);
  return out;
}

std::string_view state_name(core::TrackingState s) {
  switch (s) {
    case core::TrackingState::Tracked: return "Tracked";
    case core::TrackingState::Inferred: return "Inferred";
    case core::TrackingState::NotTracked: return "NotTracked";
  }
  return "NotTracked";
}

}  // namespace

Result<std::vector<OscMessage>> decode_osc_packet(const std::uint8_t* data, std::size_t size) {
  std::vector<OscMessage> out;
  if (size == 0) return make_error("OSC packet: empty datagram (expected a message or a bundle)");
  if (size % 4 != 0) {
    return make_error("OSC packet: ", std::to_string(size), " bytes, not a multiple of 4 (OSC 1.0 pads to 4 bytes)");
  }
  int next_bundle = 0;
  if (Status s = decode_element(data, size, 0, 0, 0, next_bundle, out); !s) return s.error();
  return out;
}

Result<std::vector<std::uint8_t>> encode_osc_message(const OscMessage& message) {
  if (message.address.empty() || message.address[0] != '/') {
    return make_error("OSC encode: address ", shown(message.address), " does not start with '/'");
  }
  if (message.types.size() != message.args.size()) {
    return make_error("OSC encode: ", std::to_string(message.types.size()), " type tags for ",
                      std::to_string(message.args.size()), " arguments");
  }
  LoMessage m;
  for (std::size_t k = 0; k < message.args.size(); ++k) {
    const OscArg& a = message.args[k];
    int r = 0;
    switch (message.types[k]) {
      case 'i': r = lo_message_add_int32(m.m, static_cast<std::int32_t>(a.i)); break;
      case 'h': r = lo_message_add_int64(m.m, a.i); break;
      case 'f': r = lo_message_add_float(m.m, static_cast<float>(a.f)); break;
      case 'd': r = lo_message_add_double(m.m, a.f); break;
      case 's': r = lo_message_add_string(m.m, a.s.c_str()); break;
      case 'S': r = lo_message_add_symbol(m.m, a.s.c_str()); break;
      case 'T': r = lo_message_add_true(m.m); break;
      case 'F': r = lo_message_add_false(m.m); break;
      case 'N': r = lo_message_add_nil(m.m); break;
      default:
        return make_error("OSC encode: type tag '", std::string(1, message.types[k]), "' (expected one of i h f d s S T F N)");
    }
    if (r != 0) return make_error("OSC encode: liblo could not add argument ", std::to_string(k));
  }
  return serialise(m.m, message.address.c_str());
}

std::string_view osc_schema_name(OscSchema schema) {
  switch (schema) {
    case OscSchema::Auto: return "auto";
    case OscSchema::KinectV2: return "kinectv2";
    case OscSchema::OSCeleton: return "osceleton";
    case OscSchema::Anatomirror: return "anatomirror";
  }
  return "auto";
}

Result<OscSchema> osc_schema_from_name(std::string_view name) {
  for (OscSchema s : {OscSchema::Auto, OscSchema::KinectV2, OscSchema::OSCeleton, OscSchema::Anatomirror}) {
    if (osc_schema_name(s) == name) return s;
  }
  return make_error("OSC schema ", shown(name), " is unknown (expected auto, kinectv2, osceleton or anatomirror)");
}

std::variant<OscEvent, OscParseError> parse_osc_message(const OscMessage& m, OscSchema schema) {
  if (m.types.size() != m.args.size()) return invalid(m, "type tags and arguments differ in number");
  if (m.address.size() < 2 || m.address[0] != '/') {
    return OscParseError{OscRefusal::UnknownAddress, "OSC address " + shown(m.address) + " belongs to no schema"};
  }
  const std::vector<std::string_view> parts = split_address(m.address);
  const std::string_view head = parts[0];
  OscSchema of = OscSchema::Auto;
  if (head == "bodies") of = OscSchema::KinectV2;
  else if (head == "joint" || head == "osceleton2" || head == "new_user" || head == "new_skel" || head == "lost_user")
    of = OscSchema::OSCeleton;
  else if (head == "anatomirror") of = OscSchema::Anatomirror;
  if (of == OscSchema::Auto || (schema != OscSchema::Auto && schema != of)) {
    return OscParseError{OscRefusal::UnknownAddress,
                         "OSC address " + shown(m.address) + " belongs to no schema" +
                             (schema == OscSchema::Auto ? std::string() : " of " + std::string(osc_schema_name(schema)))};
  }
  switch (of) {
    case OscSchema::KinectV2: return parse_kinectv2(m, parts);
    case OscSchema::OSCeleton: return parse_osceleton(m, parts);
    default: return parse_compact(m, parts);
  }
}

std::vector<std::vector<std::uint8_t>> encode_kinectv2_frame(const core::BodyFrame& frame) {
  std::vector<std::vector<std::uint8_t>> out;
  for (const core::Body& b : frame.bodies) {
    const std::string base = "/bodies/" + std::to_string(b.id);
    for (int j = 0; j < core::kJointCount; ++j) {
      const core::Joint& joint = b.joints[static_cast<std::size_t>(j)];
      LoMessage m;
      lo_message_add_float(m.m, static_cast<float>(joint.p_D.x()));
      lo_message_add_float(m.m, static_cast<float>(joint.p_D.y()));
      lo_message_add_float(m.m, static_cast<float>(joint.p_D.z()));
      lo_message_add_string(m.m, std::string(state_name(joint.state)).c_str());
      out.push_back(serialise(m.m, (base + "/joints/" + std::string(core::joint_name(core::joint_at(j)))).c_str()));
    }
    for (const char* hand : {"Left", "Right"}) {
      LoMessage m;
      lo_message_add_string(m.m, "Unknown");
      lo_message_add_string(m.m, "Low");
      out.push_back(serialise(m.m, (base + "/hands/" + hand).c_str()));
    }
  }
  return out;
}

std::vector<std::vector<std::uint8_t>> encode_compact_frame(const core::BodyFrame& frame, std::int64_t frame_number) {
  std::vector<std::vector<std::uint8_t>> out;
  const int n = static_cast<int>(std::min<std::size_t>(frame.bodies.size(), kOscMaxBodies));
  if (n == 0) {
    LoMessage m;
    lo_message_add_int32(m.m, kOscCompactVersion);
    lo_message_add_int64(m.m, frame_number);
    lo_message_add_int64(m.m, frame.timestamp_us);
    lo_message_add_int32(m.m, 0);
    out.push_back(serialise(m.m, "/anatomirror/frame"));
    return out;
  }
  for (int k = 0; k < n; ++k) {
    const core::Body& b = frame.bodies[static_cast<std::size_t>(k)];
    LoMessage m;
    lo_message_add_int32(m.m, kOscCompactVersion);
    lo_message_add_int64(m.m, static_cast<std::int64_t>(b.id));
    lo_message_add_int64(m.m, frame_number);
    lo_message_add_int64(m.m, frame.timestamp_us);
    lo_message_add_int32(m.m, n);
    std::string states;
    for (const core::Joint& j : b.joints) {
      states += j.state == core::TrackingState::Tracked ? 'T' : j.state == core::TrackingState::Inferred ? 'I' : 'N';
    }
    lo_message_add_string(m.m, states.c_str());
    for (const core::Joint& j : b.joints) {
      for (int c = 0; c < 3; ++c) lo_message_add_float(m.m, static_cast<float>(j.p_D[c]));
    }
    for (const core::Joint& j : b.joints) {
      for (double c : {j.q_DJ.w(), j.q_DJ.x(), j.q_DJ.y(), j.q_DJ.z()}) lo_message_add_float(m.m, static_cast<float>(c));
    }
    out.push_back(serialise(m.m, "/anatomirror/body"));
  }
  return out;
}

std::vector<std::uint8_t> encode_compact_camera(const core::CameraModel& c, bool colour) {
  LoMessage m;
  lo_message_add_int32(m.m, kOscCompactVersion);
  lo_message_add_string(m.m, colour ? "colour" : "depth");
  lo_message_add_int32(m.m, c.width);
  lo_message_add_int32(m.m, c.height);
  for (double v : {c.fx, c.fy, c.cx, c.cy}) lo_message_add_float(m.m, static_cast<float>(v));
  for (int k = 0; k < 9; ++k) lo_message_add_float(m.m, static_cast<float>(c.R_KD(k / 3, k % 3)));
  for (int k = 0; k < 3; ++k) lo_message_add_float(m.m, static_cast<float>(c.t_KD[k]));
  return serialise(m.m, "/anatomirror/camera");
}

}  // namespace anatomirror::io
