// The OSC receiver (`osc://HOST:PORT`) and sender: a UDP socket of our own, bound to loopback
// unless the URL names another address (liblo 0.31's servers bind every interface), each
// datagram decoded by liblo (osc_schema.cpp) on a receiver thread that puts frames together
// (osc_assembler.cpp) into a bounded queue; next() takes from it.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "anatomirror/io/osc.hpp"

namespace anatomirror::io {
namespace {

using Clock = std::chrono::steady_clock;

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string errno_text() { return std::strerror(errno); }

std::string endpoint(const std::string& host, int port) { return "osc://" + host + ":" + std::to_string(port); }

// An IPv4 address of `host` (a name or dotted quad).
Result<sockaddr_in> resolve(const std::string& host, int port, const std::string& where) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  const int rc = getaddrinfo(host.c_str(), nullptr, &hints, &found);
  if (rc != 0 || found == nullptr) {
    return make_error(where, ": cannot resolve host '", host, "' (", gai_strerror(rc), "; expected an IPv4 address or name)");
  }
  sockaddr_in addr{};
  std::memcpy(&addr, found->ai_addr, sizeof addr);
  freeaddrinfo(found);
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  return addr;
}

void clear_images(core::SensorFrame& frame) {
  frame.depth.width = frame.depth.height = 0;
  frame.depth.mm.clear();
  frame.colour.width = frame.colour.height = 0;
  frame.colour.rgb.clear();
  frame.body_index.width = frame.body_index.height = 0;
  frame.body_index.index.clear();
  frame.body_slot.clear();
}

class OscSourceImpl final : public OscSource {
 public:
  OscSourceImpl(OscSourceOptions options, int fd, int port)
      : options_(std::move(options)), fd_(fd), port_(port), assembler_(options_.frame_gap_s) {
    info_.source = endpoint(options_.host, port_) + " (OSC, schema " + std::string(osc_schema_name(options_.schema)) + ")";
    info_.nominal_fps = options_.nominal_fps;
    info_.frame_count = -1;
    info_.live = true;  // a sender in real time: played as it comes, frames dropped when the mirror falls behind
    t0_ = Clock::now();
    last_frame_ = t0_;
    thread_ = std::thread([this] { receive_loop(); });
  }

  ~OscSourceImpl() override { stop(); }

  const SourceInfo& info() const override { return info_; }
  int port() const override { return port_; }

  OscStats stats() const override {
    std::lock_guard lock(mutex_);
    return stats_;
  }

  std::string end_reason() const override {
    std::lock_guard lock(mutex_);
    return end_reason_;
  }

  Result<bool> next(core::SensorFrame& frame) override {
    std::unique_lock lock(mutex_);
    if (ended_) return false;
    while (queue_.empty() && !failed_) {
      if (options_.idle_timeout_s <= 0) {
        cv_.wait(lock);
        continue;
      }
      const auto deadline = last_frame_ + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(options_.idle_timeout_s));
      if (cv_.wait_until(lock, deadline) == std::cv_status::timeout && queue_.empty() && Clock::now() >= deadline) {
        return end_idle(lock);
      }
    }
    if (queue_.empty()) {  // the receiver failed and nothing is left
      ended_ = true;
      return *failed_;
    }
    if (pending_depth_) info_.depth_camera = *std::exchange(pending_depth_, std::nullopt);
    if (pending_colour_) info_.colour_camera = *std::exchange(pending_colour_, std::nullopt);
    frame.index = stats_.frames_delivered++;
    frame.bodies = std::move(queue_.front());
    queue_.pop_front();
    clear_images(frame);
    return true;
  }

  Status rewind() override {
    std::lock_guard lock(mutex_);
    if (ended_ || stats_.frames_delivered == 0) return {};
    return make_error(info_.source, ": a live stream cannot be rewound (", std::to_string(stats_.frames_delivered),
                      " frames already given; expected rewind only before the first frame or after the end)");
  }

 private:
  Result<bool> end_idle(std::unique_lock<std::mutex>& lock) {
    ended_ = true;
    const OscStats s = stats_;
    const std::string what = "no frame for " + fmt(options_.idle_timeout_s) + " s (idle timeout)";
    lock.unlock();
    stop();
    lock.lock();
    if (s.frames_delivered == 0) {
      end_reason_ = what + " before any frame";
      return make_error(info_.source, ": ", what, "; no frame arrived at all: is the sender running and sending to this "
                        "address and port? (", s.summary(), ")");
    }
    end_reason_ = what + " after " + std::to_string(s.frames_delivered) + " frames";
    return false;
  }

  // Called by the reader's thread only (next() and the destructor).
  void stop() {
    stopping_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }

  std::int64_t now_us() const {
    return std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - t0_).count();
  }

  void receive_loop() {
    std::vector<std::uint8_t> buffer(options_.max_packet_bytes + 1);
    const double rate = options_.max_packets_per_s;
    const double burst = std::max(100.0, rate / 10.0);
    double tokens = burst;
    std::int64_t refilled_us = now_us();
    while (!stopping_.load()) {
      int wait_ms = 50;
      {
        std::lock_guard lock(mutex_);
        if (auto d = assembler_.next_deadline_us()) {
          wait_ms = static_cast<int>(std::clamp<std::int64_t>((*d - now_us()) / 1000 + 1, 0, 50));
        }
      }
      pollfd p{fd_, POLLIN, 0};
      const int ready = ::poll(&p, 1, wait_ms);
      if (ready < 0 && errno != EINTR) {
        fail(make_error(info_.source, ": the socket failed (", errno_text(), ")"));
        return;
      }
      std::lock_guard lock(mutex_);
      // At most 512 datagrams between checks of the queue and the stop flag.
      for (int k = 0; ready > 0 && k < 512; ++k) {
        const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT | MSG_TRUNC);
        if (n < 0) break;  // EAGAIN: drained
        const std::int64_t t = now_us();
        ++stats_.datagrams;
        tokens = std::min(burst, tokens + (t - refilled_us) * 1e-6 * rate);
        refilled_us = t;
        if (tokens < 1.0) {
          ++stats_.flood;
          continue;
        }
        tokens -= 1.0;
        if (static_cast<std::size_t>(n) > options_.max_packet_bytes) {
          ++stats_.oversized;
          continue;
        }
        handle(buffer.data(), static_cast<std::size_t>(n), t);
      }
      assembler_.poll(now_us(), stats_);
      take_ready();
    }
  }

  void handle(const std::uint8_t* data, std::size_t n, std::int64_t t) {
    Result<std::vector<OscMessage>> messages = decode_osc_packet(data, n);
    if (!messages) {
      ++stats_.malformed;
      return;
    }
    stats_.messages += static_cast<std::int64_t>(messages->size());
    int bundle = 0;
    for (const OscMessage& m : *messages) {
      if (bundle != 0 && m.bundle != bundle) assembler_.end_bundle(t, stats_);
      bundle = m.bundle;
      auto parsed = parse_osc_message(m, options_.schema);
      if (const auto* refused = std::get_if<OscParseError>(&parsed)) {
        ++(refused->kind == OscRefusal::UnknownAddress ? stats_.unknown_address : stats_.invalid);
        continue;
      }
      const OscEvent& event = std::get<OscEvent>(parsed);
      if (const auto* camera = std::get_if<OscCameraEvent>(&event)) {
        (camera->colour ? pending_colour_ : pending_depth_) = camera->camera;
        continue;
      }
      assembler_.add(event, t, m.bundle != 0, stats_);
    }
    if (bundle != 0) assembler_.end_bundle(t, stats_);
    take_ready();
  }

  // Moves the assembled frames into the bounded queue (under mutex_).
  void take_ready() {
    auto& ready = assembler_.ready();
    if (ready.empty()) return;
    for (core::BodyFrame& f : ready) {
      if (queue_.size() >= options_.queue_frames) {
        queue_.pop_front();
        ++stats_.queue_full;
      }
      queue_.push_back(std::move(f));
    }
    ready.clear();
    last_frame_ = Clock::now();
    cv_.notify_all();
  }

  void fail(Error e) {
    std::lock_guard lock(mutex_);
    failed_ = std::move(e);
    cv_.notify_all();
  }

  OscSourceOptions options_;
  int fd_;
  int port_;
  SourceInfo info_;
  Clock::time_point t0_;
  std::thread thread_;
  std::atomic<bool> stopping_{false};

  mutable std::mutex mutex_;  // guards everything below, and the assembler
  std::condition_variable cv_;
  OscAssembler assembler_;
  OscStats stats_;
  std::deque<core::BodyFrame> queue_;
  Clock::time_point last_frame_;
  std::optional<core::CameraModel> pending_depth_, pending_colour_;
  std::optional<Error> failed_;
  bool ended_ = false;
  std::string end_reason_;
};

Result<double> number_param(std::string_view url, std::string_view key, std::string_view value) {
  const std::string v(value);
  char* end = nullptr;
  errno = 0;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size() || errno != 0 || !std::isfinite(d)) {
    return make_error(std::string(url), ": ", std::string(key), "='", v, "' is not a number");
  }
  return d;
}

}  // namespace

Status OscSourceOptions::validate() const {
  auto bad = [](const std::string& what, const std::string& got, const std::string& want) {
    return make_error("OSC options: ", what, " = ", got, ". Violated constraint: ", want);
  };
  if (host.empty()) return bad("host", "''", "an IPv4 address or name (127.0.0.1 for this machine only)");
  if (port < 0 || port > 65535) return bad("port", std::to_string(port), "0 to 65535 (0: any free port)");
  if (!std::isfinite(idle_timeout_s) || idle_timeout_s < 0) return bad("idle_timeout", fmt(idle_timeout_s), "≥ 0 s (0: never)");
  if (!std::isfinite(frame_gap_s) || frame_gap_s < 0.0005 || frame_gap_s > 1.0) {
    return bad("frame_gap", fmt(frame_gap_s * 1e3) + " ms", "0.5 to 1000 ms");
  }
  if (max_packet_bytes < 64 || max_packet_bytes > 65507) {
    return bad("max_packet_bytes", std::to_string(max_packet_bytes), "64 to 65507 (a UDP datagram's payload)");
  }
  if (!std::isfinite(max_packets_per_s) || max_packets_per_s < 1) return bad("max_rate", fmt(max_packets_per_s), "≥ 1 datagram/s");
  if (queue_frames < 1 || queue_frames > 100000) return bad("queue", std::to_string(queue_frames), "1 to 100000 frames");
  if (!std::isfinite(nominal_fps) || nominal_fps <= 0 || nominal_fps > 1000) return bad("fps", fmt(nominal_fps), "0 to 1000 Hz");
  return {};
}

bool is_osc_url(std::string_view input) { return input.rfind("osc://", 0) == 0; }

Result<OscSourceOptions> parse_osc_url(std::string_view url) {
  if (!is_osc_url(url)) return make_error(std::string(url), ": not an osc:// URL (expected osc://HOST:PORT)");
  OscSourceOptions o;
  std::string_view rest = url.substr(6);
  std::string_view query;
  if (const auto q = rest.find('?'); q != std::string_view::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  if (const auto colon = rest.rfind(':'); colon != std::string_view::npos) {
    const std::string p(rest.substr(colon + 1));
    rest = rest.substr(0, colon);
    char* end = nullptr;
    const long v = std::strtol(p.c_str(), &end, 10);
    if (p.empty() || end != p.c_str() + p.size() || v < 0 || v > 65535) {
      return make_error(std::string(url), ": port '", p, "' is not a number from 0 to 65535");
    }
    o.port = static_cast<int>(v);
  }
  if (rest.find('/') != std::string_view::npos || rest.find('@') != std::string_view::npos) {
    return make_error(std::string(url), ": host '", std::string(rest), "' (expected osc://HOST:PORT, no path)");
  }
  if (!rest.empty()) o.host = std::string(rest);
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string_view::npos) return make_error(std::string(url), ": '", std::string(item), "' is not key=value");
    const std::string_view key = item.substr(0, eq), value = item.substr(eq + 1);
    if (key == "schema") {
      auto s = osc_schema_from_name(value);
      if (!s) return make_error(std::string(url), ": ", s.error().message);
      o.schema = *s;
      continue;
    }
    auto v = number_param(url, key, value);
    if (!v) return v.error();
    if (key == "idle_timeout") o.idle_timeout_s = *v;
    else if (key == "frame_gap_ms") o.frame_gap_s = *v * 1e-3;
    else if (key == "max_packet_bytes") o.max_packet_bytes = static_cast<std::size_t>(std::clamp(*v, 0.0, 1e9));
    else if (key == "max_rate") o.max_packets_per_s = *v;
    else if (key == "queue") o.queue_frames = static_cast<std::size_t>(std::clamp(*v, 0.0, 1e9));
    else if (key == "fps") o.nominal_fps = *v;
    else {
      return make_error(std::string(url), ": unknown key '", std::string(key),
                        "' (expected schema, idle_timeout, frame_gap_ms, max_packet_bytes, max_rate, queue or fps)");
    }
  }
  if (Status s = o.validate(); !s) return make_error(std::string(url), ": ", s.error().message);
  return o;
}

std::string osc_url_with(std::string_view url, std::string_view key, std::string_view value) {
  std::string base(url), query;
  if (const auto q = base.find('?'); q != std::string::npos) {
    query = base.substr(q + 1);
    base.resize(q);
  }
  std::string out_query;
  std::string_view rest = query;
  while (!rest.empty()) {
    const auto amp = rest.find('&');
    const std::string_view item = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view() : rest.substr(amp + 1);
    if (item.empty() || item.substr(0, item.find('=')) == key) continue;
    if (!out_query.empty()) out_query += '&';
    out_query.append(item);
  }
  if (!out_query.empty()) out_query += '&';
  out_query.append(key).append("=").append(value);
  return base.append("?").append(out_query);
}

Result<std::unique_ptr<OscSource>> open_osc_source(const OscSourceOptions& options) {
  const std::string where = endpoint(options.host, options.port);
  if (Status s = options.validate(); !s) return make_error(where, ": ", s.error().message);
  auto addr = resolve(options.host, options.port, where);
  if (!addr) return addr.error();
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return make_error(where, ": cannot create a UDP socket (", errno_text(), ")");
  const int rcvbuf = 1 << 20;  // a burst of six bodies' 162 datagrams, many times over
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&*addr), sizeof *addr) != 0) {
    const std::string why = errno_text();
    ::close(fd);
    return make_error(where, ": cannot listen (", why, "; expected a free UDP port on an address of this machine)");
  }
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
  return std::unique_ptr<OscSource>(std::make_unique<OscSourceImpl>(options, fd, ntohs(bound.sin_port)));
}

const OscSource* as_osc_source(const FrameSource& source) { return dynamic_cast<const OscSource*>(&source); }

// ---- sending ---------------------------------------------------------------------------

Result<OscSender> OscSender::open(const std::string& host, int port) {
  const std::string where = endpoint(host, port);
  if (port < 1 || port > 65535) return make_error(where, ": port ", std::to_string(port), " (expected 1 to 65535)");
  auto addr = resolve(host, port, where);
  if (!addr) return addr.error();
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return make_error(where, ": cannot create a UDP socket (", errno_text(), ")");
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&*addr), sizeof *addr) != 0) {
    const std::string why = errno_text();
    ::close(fd);
    return make_error(where, ": cannot send there (", why, ")");
  }
  return OscSender(fd, where);
}

OscSender::OscSender(OscSender&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), where_(std::move(other.where_)), sent_(other.sent_) {}

OscSender& OscSender::operator=(OscSender&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    where_ = std::move(other.where_);
    sent_ = other.sent_;
  }
  return *this;
}

OscSender::~OscSender() {
  if (fd_ >= 0) ::close(fd_);
}

Status OscSender::send(const std::vector<std::uint8_t>& datagram) {
  if (fd_ < 0) return make_error("OSC sender: used after being moved from");
  for (int attempt = 0;; ++attempt) {
    const ssize_t n = ::send(fd_, datagram.data(), datagram.size(), 0);
    if (n == static_cast<ssize_t>(datagram.size())) break;
    // Nobody listening yet (an ICMP port unreachable from an earlier datagram): UDP goes on.
    if (n < 0 && errno == ECONNREFUSED) break;
    // The socket buffer is full: wait for it briefly, then give up on this datagram.
    if (n < 0 && (errno == ENOBUFS || errno == EAGAIN) && attempt < 3) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      continue;
    }
    return make_error(where_, ": cannot send a ", std::to_string(datagram.size()), "-byte datagram (",
                      n < 0 ? errno_text() : "short write", ")");
  }
  ++sent_;
  return {};
}

}  // namespace anatomirror::io
