// Seed corpora for the libFuzzer targets, written by the project's own writers and test
// fixtures (never copied from ../shared/data): `fuzz_seeds OUT` writes OUT/<target>/<seed>.
// Every seed is read back by its reader and must be accepted, so fuzzing starts from valid
// files and gets past the first checks; the program fails when one is not.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/anatomy/import.hpp"
#include "anatomirror/anatomy/mesh_io.hpp"
#include "anatomirror/io/ansur.hpp"
#include "anatomirror/io/frame_source.hpp"
#include "anatomirror/io/mkv.hpp"
#include "anatomirror/io/osc.hpp"
#include "anatomirror/io/readers.hpp"
#include "anatomirror/io/recording.hpp"
#include "anatomirror/kinect/session.hpp"
#include "anatomirror/track/pose.hpp"
#include "fuzz_common.hpp"
#include "io/io_fixtures.hpp"  // tests/: the NTU and Azure texts of the reader tests

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
extern "C" {
#include <libavformat/avformat.h>
}

namespace {

using namespace anatomirror;
namespace fs = std::filesystem;
using core::JointId;

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class Seeds {
 public:
  Seeds(fs::path out, fs::path work) : out_(std::move(out)), work_(std::move(work)) {}

  /// Writes `bytes` as OUT/target/name, after `accepted()` says its reader takes it.
  void add(const std::string& target, const std::string& name, const std::string& bytes, bool accepted,
           const std::string& why = {}) {
    fs::create_directories(out_ / target);
    fuzz::write_file(out_ / target / name, bytes);
    std::printf("%-18s %-24s %6zu bytes  %s\n", target.c_str(), name.c_str(), bytes.size(),
                accepted ? "read" : ("REJECTED: " + why).c_str());
    if (!accepted) ok_ = false;
  }
  template <typename R>
  void add(const std::string& target, const std::string& name, const std::string& bytes, const R& result) {
    add(target, name, bytes, result.ok(), result.ok() ? std::string() : result.error().message);
  }
  const fs::path& work() const { return work_; }
  bool ok() const { return ok_; }

 private:
  fs::path out_, work_;
  bool ok_ = true;
};

// ---------------------------------------------------------------------------------------
// reader_fuzz: selector byte + file

// A CMU MotionBuilder-named skeleton (the names read_bvh maps), as tests/io/bvh_test.cpp's
// TestClip writes it, with `frames` frames of a slow knee bend.
std::string bvh_text(int frames) {
  struct J {
    std::string name;
    int parent;
    double x, y, z;
    bool end;
  };
  std::vector<J> js;
  auto add = [&](const std::string& n, int p, double x, double y, double z, bool end = false) {
    js.push_back({n, p, x, y, z, end});
    return static_cast<int>(js.size()) - 1;
  };
  const int hips = add("Hips", -1, 0, 0, 0);
  for (double s : {1.0, -1.0}) {
    const std::string S = s > 0 ? "Left" : "Right";
    int j = add(S + "UpLeg", hips, s * 1.5, -1.5, 0);
    j = add(S + "Leg", j, 0, -7.5, 0);
    j = add(S + "Foot", j, 0, -7.5, 0);
    add(S + "ToeBase", j, 0, -1.0, 2.0, true);
  }
  const int spine = add("Spine", hips, 0, 2, 0);
  const int spine1 = add("Spine1", spine, 0, 2, 0);
  const int neck1 = add("Neck1", spine1, 0, 2, 0);
  add("Head", neck1, 0, 1.5, 0, true);
  for (double s : {1.0, -1.0}) {
    const std::string S = s > 0 ? "Left" : "Right";
    int j = add(S + "Arm", spine1, s * 3, 1.5, 0);
    j = add(S + "ForeArm", j, s * 5, 0, 0);
    const int hand = add(S + "Hand", j, s * 3.5, 0, 0);
    add(S + "HandIndex1", hand, s * 0.7, 0, 0, true);
    add(std::string(s > 0 ? "L" : "R") + "Thumb", hand, 0, 0, 0, true);
  }
  std::ostringstream out;
  std::function<void(int, int)> emit = [&](int i, int depth) {
    const J& j = js[static_cast<std::size_t>(i)];
    const std::string pad(static_cast<std::size_t>(depth) * 2, ' ');
    out << pad << (j.parent < 0 ? "ROOT " : "JOINT ") << j.name << "\n" << pad << "{\n";
    out << pad << "  OFFSET " << j.x << ' ' << j.y << ' ' << j.z << "\n";
    out << pad << "  CHANNELS " << (j.parent < 0 ? "6 Xposition Yposition Zposition" : "3")
        << " Zrotation Yrotation Xrotation\n";
    for (std::size_t c = 0; c < js.size(); ++c) {
      if (js[c].parent == i) emit(static_cast<int>(c), depth + 1);
    }
    if (j.end) out << pad << "  End Site\n" << pad << "  {\n" << pad << "    OFFSET 0 0.5 0\n" << pad << "  }\n";
    out << pad << "}\n";
  };
  out << "HIERARCHY\n";
  emit(0, 0);
  out << "MOTION\nFrames: " << frames << "\nFrame Time: 0.0083333\n";
  for (int f = 0; f < frames; ++f) {
    out << "0 17 " << 0.1 * f;
    for (const J& j : js) out << ' ' << (j.name.find("Leg") != std::string::npos ? 5.0 * f : 0.0) << " 0 " << (j.name == "Hips" ? 1 : 0);
    out << "\n";
  }
  return out.str();
}

core::BodyStream small_stream(int frames) {
  core::BodyStream s;
  s.source = "fuzz seed";
  for (int f = 0; f < frames; ++f) {
    core::BodyFrame frame;
    frame.timestamp_us = 1000 + 33333LL * f;
    if (f % 2 == 0) {
      core::Body b;
      b.id = test::ntu_body_id(0);
      for (int j = 0; j < core::kJointCount; ++j) {
        core::Joint& joint = b.joints[static_cast<std::size_t>(j)];
        joint.p_D = Eigen::Vector3d(0.1 * j - 1.2, 0.5 - 0.01 * j, 2.5 + 0.001 * f);
        joint.q_DJ = Eigen::Quaterniond(0.9, 0.3, 0.3, 0.1).normalized();
        joint.state = j == 7 ? core::TrackingState::Inferred : core::TrackingState::Tracked;
      }
      frame.bodies.push_back(b);
    }
    s.frames.push_back(frame);
  }
  return s;
}

void reader_seeds(Seeds& seeds) {
  const fs::path w = seeds.work();
  auto text_seed = [&](char selector, const std::string& name, const std::string& file, const std::string& text,
                       auto read) {
    fuzz::write_file(w / file, text);
    seeds.add("reader_fuzz", name, std::string(1, selector) + text, read(w / file));
  };
  text_seed('\0', "ntu_1_0_2", "a.skeleton", test::ntu_text({1, 0, 2}),
            [](const fs::path& p) { return io::read_ntu_skeleton(p); });
  text_seed('\0', "ntu_crlf", "b.skeleton", test::ntu_text({2}, "\r\n"),
            [](const fs::path& p) { return io::read_ntu_skeleton(p); });
  text_seed('\1', "bvh_3", "a.bvh", bvh_text(3), [](const fs::path& p) { return io::read_bvh(p); });
  text_seed('\2', "azure_3x1", "a.csv", test::azure_text(3), [](const fs::path& p) { return io::read_azure_kinect_csv(p); });
  text_seed('\2', "azure_2x2_crlf", "b.csv", test::azure_text(2, 2, "\r\n"),
            [](const fs::path& p) { return io::read_azure_kinect_csv(p); });
  // Recording version 1 and 2 without images: manifest, NUL, bodies.csv.
  for (int version : {1, 2}) {
    const fs::path rec = w / ("rec_v" + std::to_string(version));
    if (!io::write_recording(rec, small_stream(3))) continue;
    std::string manifest = read_bytes(rec / "manifest.json");
    if (version == 1) {
      nlohmann::json m = nlohmann::json::parse(manifest);
      m["version"] = 1;
      manifest = m.dump(1);
      fuzz::write_file(rec / "manifest.json", manifest);
    }
    seeds.add("reader_fuzz", "recording_v" + std::to_string(version),
              std::string(1, '\3') + manifest + std::string(1, '\0') + read_bytes(rec / "bodies.csv"),
              io::read_recording(rec));
  }
  text_seed('\4', "ansur", "ansur.csv",
            "subjectid,stature,handlength,footlength,weightkg,Date,Gender\n"
            "1,1756,190,270,815,4-Oct-10,Male\n2,1620,175,242,622,5-Oct-10,Female\n",
            [](const fs::path& p) { return io::read_ansur_csv(p); });
}

// ---------------------------------------------------------------------------------------
// recording_fuzz: the files of a version-2 recording as sections

// Frame f as tests/io/frame_source_test.cpp makes them: a depth ramp with a no-reading
// corner, a body-index block per body, smooth colour; bodies in even frames.
core::SensorFrame sensor_frame(int f, int dw, int dh, int cw, int ch, int bodies) {
  core::SensorFrame s;
  s.index = f;
  s.bodies = small_stream(f + 1).frames.back();
  s.bodies.bodies.clear();
  const std::uint8_t slots[2] = {3, 0};
  for (int b = 0; b < bodies; ++b) {
    core::Body body = small_stream(1).frames[0].bodies[0];
    body.id += static_cast<std::uint64_t>(b);
    s.bodies.bodies.push_back(body);
    s.body_slot.push_back(slots[b]);
  }
  if (dw > 0) {
    s.depth.resize(dw, dh);
    s.body_index.resize(dw, dh);
    for (int v = 0; v < dh; ++v) {
      for (int u = 0; u < dw; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(dw) + static_cast<std::size_t>(u);
        s.depth.mm[i] = static_cast<std::uint16_t>(v == 0 && u < 2 ? 0 : 500 + 10 * u + 20 * v + f);
        s.body_index.index[i] = core::BodyIndexImage::kNoBody;
        for (int b = 0; b < bodies; ++b) {
          if (u >= 1 + 3 * b && u < 3 + 3 * b && v >= 1 && v < dh - 1) s.body_index.index[i] = slots[b];
        }
      }
    }
  }
  if (cw > 0) {
    s.colour.resize(cw, ch);
    for (int v = 0; v < ch; ++v) {
      for (int u = 0; u < cw; ++u) {
        std::uint8_t* p = &s.colour.rgb[(static_cast<std::size_t>(v) * static_cast<std::size_t>(cw) + static_cast<std::size_t>(u)) * 3];
        p[0] = static_cast<std::uint8_t>(255 * u / cw);
        p[1] = static_cast<std::uint8_t>(255 * v / ch);
        p[2] = static_cast<std::uint8_t>(128 + 60 * std::sin((u + v) / 3.0));
      }
    }
  }
  return s;
}

void recording_seed(Seeds& seeds, const std::string& name, int dw, int dh, int cw, int ch, const std::vector<int>& bodies) {
  const fs::path rec = seeds.work() / ("take_" + name);
  io::RecordingWriterOptions options;
  options.colour = io::ColourEncoding::Jpeg;
  options.source = "fuzz seed";
  auto w = io::RecordingWriter::open(rec, options);
  Status status = w ? Status{} : Status{w.error()};
  // Every frame has frame 0's images, as recording_fuzz writes them.
  const core::SensorFrame first = sensor_frame(0, dw, dh, cw, ch, bodies[0]);
  for (std::size_t f = 0; status && f < bodies.size(); ++f) {
    core::SensorFrame frame = sensor_frame(static_cast<int>(f), dw, dh, cw, ch, bodies[f]);
    frame.depth = first.depth;
    frame.colour = first.colour;
    frame.body_index = first.body_index;
    status = w->write(frame);
  }
  if (status) status = w->finish();
  if (!status) {
    seeds.add("recording_fuzz", name, "", false, status.error().message);
    return;
  }
  auto file = [&](const fs::path& p) { return fs::exists(rec / p) ? read_bytes(rec / p) : std::string(); };
  std::vector<std::string> sections = {file("manifest.json"), file("bodies.csv")};
  if (dw > 0 || cw > 0) {
    sections.push_back(file("body_slots.csv"));
    sections.push_back(file("depth/000000.png"));
    sections.push_back(file("body_index/000000.png"));
    sections.push_back(file("color/000000.jpg"));
  }
  // Played back as the target plays it.
  Status played;
  auto source = io::open_source(rec);
  if (!source) {
    played = source.error();
  } else {
    core::SensorFrame frame;
    for (int pass = 0; pass < 2 && played; ++pass) {
      while (true) {
        const Result<bool> more = (*source)->next(frame);
        if (!more) {
          played = more.error();
          break;
        }
        if (!*more) break;
      }
      if (played) played = (*source)->rewind();
    }
  }
  seeds.add("recording_fuzz", name, fuzz::join_sections(sections), played.ok(), played.ok() ? "" : played.error().message);
}

void recording_seeds(Seeds& seeds) {
  recording_seed(seeds, "depth_index_jpeg", 6, 4, 8, 6, {1, 2});
  recording_seed(seeds, "depth_index", 6, 4, 0, 0, {2, 0});
  recording_seed(seeds, "colour_only", 0, 0, 16, 8, {1, 1});
  recording_seed(seeds, "bodies_only", 0, 0, 0, 0, {1, 0, 1});
}

// ---------------------------------------------------------------------------------------
// anatomy_fuzz: selector byte + file

anatomy::Mesh box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  anatomy::Mesh m;
  for (int i = 0; i < 8; ++i) m.positions.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                 {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  m.compute_normals();
  return m;
}

// tests/anatomy/gltf_test.cpp's small model, smaller: a rigid bone and an unrigged skin.
anatomy::AnatomyModel small_model() {
  using namespace anatomy;
  AnatomyModel m;
  m.sex = Sex::Female;
  m.stature_m = 1.63;
  m.source = "fuzz seed";
  m.skeleton = skeleton_for(BodyParameters{Sex::Female, 1.63});
  m.joints_A = track::forward_kinematics(m.bind_pose, m.skeleton);
  Structure bone;
  bone.name = "right femur";
  bone.fma_id = "FMA24474";
  bone.system = System::Bone;
  bone.side = Side::Right;
  bone.region = Region::RightLeg;
  bone.segment = JointId::HipRight;
  bone.mesh = box({0.05f, 0.5f, -0.03f}, {0.12f, 0.9f, 0.03f});
  bone.weights.assign(bone.mesh.positions.size(), VertexWeights{{core::index(JointId::HipRight), 0, 0, 0}, {1, 0, 0, 0}});
  Structure skin;
  skin.name = "skin";
  skin.system = System::Skin;
  skin.segment = JointId::SpineMid;
  skin.rigid = false;
  skin.mesh = box({-0.2f, 0.0f, -0.15f}, {0.2f, 1.6f, 0.15f});
  skin.mesh.normals.clear();
  skin.vertex_region = {0, 1, 2, 3, 4, 0, 1, 2};
  m.structures = {bone, skin};
  return m;
}

// A glTF from another tool: one triangle, two nodes (one a child with a transform), the
// buffer as a data URI.
std::string foreign_gltf() {
  const float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const std::uint16_t idx[3] = {0, 1, 2};
  std::string bin(reinterpret_cast<const char*>(xyz), sizeof xyz);
  bin.append(reinterpret_cast<const char*>(idx), sizeof idx);
  bin.append(2, '\0');
  static const char* kB64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string b64;
  for (std::size_t i = 0; i < bin.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bin.size() - i);
    std::uint32_t v = 0;
    for (std::size_t k = 0; k < 3; ++k) v = v << 8 | (k < n ? static_cast<std::uint8_t>(bin[i + k]) : 0u);
    for (std::size_t k = 0; k < 4; ++k) b64 += k <= n ? kB64[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return R"({"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
  "nodes": [{"name": "left femur", "children": [1], "translation": [0.1, 0.5, 0]},
            {"name": "left tibia", "mesh": 0, "rotation": [0, 0.7071068, 0, 0.7071068], "scale": [1, 2, 1]}],
  "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
  "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
                {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
  "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
  "buffers": [{"byteLength": 44, "uri": "data:application/octet-stream;base64,)" +
         b64 + "\"}]}\n";
}

void anatomy_seeds(Seeds& seeds) {
  const fs::path w = seeds.work();
  auto mesh_seed = [&](char selector, const std::string& name, const std::string& file, const std::string& bytes) {
    fuzz::write_file(w / file, bytes);
    seeds.add("anatomy_fuzz", name, std::string(1, selector) + bytes, anatomy::read_mesh_file((w / file).string()));
  };
  // tests/anatomy/mesh_io_test.cpp's files.
  mesh_seed('\0', "obj_quad", "quad.obj",
            "# a unit square and a stray edge\no quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\n"
            "vn 0 0 1\ns off\nf 1//1 2//1 3//1 4//1\nl 4 5\n");
  mesh_seed('\0', "obj_box", "box.obj",
            "o box\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\nvt 0 0\nvt 1 0\nvt 0 1\n"
            "g sides\nf 1/1 3/2 2/3\nf 2 3 4\nf 5 6 7\nf 6 8 7\nf -8 -7 -4 -3\ng top\nusemtl none\nf 3 7 8 4\n");
  mesh_seed('\1', "stl_ascii", "tetra.stl",
            "solid tetra\n"
            " facet normal 0 0 -1\n  outer loop\n   vertex 0 0 0\n   vertex 0 1 0\n   vertex 1 0 0\n  endloop\n endfacet\n"
            " facet normal 0 -1 0\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 0 1\n  endloop\n endfacet\n"
            " facet normal -1 0 0\n  outer loop\n   vertex 0 0 0\n   vertex 0 0 1\n   vertex 0 1 0\n  endloop\n endfacet\n"
            " facet normal 1 1 1\n  outer loop\n   vertex 1 0 0\n   vertex 0 1 0\n   vertex 0 0 1\n  endloop\n endfacet\n"
            "endsolid tetra\n");
  {
    const float tris[4][9] = {{0, 0, 0, 0, 1, 0, 1, 0, 0}, {0, 0, 0, 1, 0, 0, 0, 0, 1}, {0, 0, 0, 0, 0, 1, 0, 1, 0}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    std::string s(80, ' ');
    s.replace(0, 5, "solid");
    const std::uint32_t n = 4;
    s.append(reinterpret_cast<const char*>(&n), 4);
    for (const auto& t : tris) {
      const float normal[3] = {0, 0, 0};
      s.append(reinterpret_cast<const char*>(normal), 12);
      s.append(reinterpret_cast<const char*>(t), 36);
      s.append(2, '\0');
    }
    mesh_seed('\1', "stl_binary", "tetra_bin.stl", s);
  }
  // The project's own glTF (write_gltf), text and binary, and a foreign one.
  const anatomy::AnatomyModel model = small_model();
  for (const char* ext : {".gltf", ".glb"}) {
    const std::string file = (w / (std::string("model") + ext)).string();
    const Status written = anatomy::write_gltf(model, file);
    const std::string bytes = read_bytes(file);
    const char selector = std::string(ext) == ".gltf" ? '\2' : '\3';
    const std::string name = std::string("anatomirror") + (selector == '\2' ? "_gltf" : "_glb");
    if (!written) {
      seeds.add("anatomy_fuzz", name, "", false, written.error().message);
      continue;
    }
    auto back = anatomy::read_gltf(file);
    auto meshes = anatomy::read_mesh_file(file);
    seeds.add("anatomy_fuzz", name, std::string(1, selector) + bytes, back.ok() && meshes.ok(),
              !back ? back.error().message : !meshes ? meshes.error().message : "");
  }
  {
    const std::string file = (w / "foreign.gltf").string();
    const std::string text = foreign_gltf();
    fuzz::write_file(file, text);
    auto back = anatomy::read_gltf(file);
    seeds.add("anatomy_fuzz", "foreign_gltf", std::string(1, '\2') + text, back);
  }
  // tests/anatomy/import_test.cpp's mapping.
  const std::string mapping =
      R"({ "units_to_m": 0.001, "up": "z", "front": "-y", "offset_m": [0, 0.1, 0], "unmatched": "skip",
    "structures": [ {"match": "FJ3365", "name": "right femur", "system": "bone", "side": "right",
                     "region": "right_leg", "segment": "HipRight", "fma_id": "FMA24474"},
                    {"match": "*muscle*", "system": "muscle", "rigid": false}, {"match": "junk*", "skip": true} ] }
// comments are allowed
)";
  seeds.add("anatomy_fuzz", "mapping", std::string(1, '\4') + mapping, anatomy::parse_mapping(mapping, "mapping.json"));
}

// ---------------------------------------------------------------------------------------
// ground_truth_fuzz: ground_truth.json as kinect::ground_truth_json writes it

void ground_truth_seeds(Seeds& seeds) {
  kinect::Session s;
  s.options.seed = 7;
  anatomy::AnatomyModel& A = s.subject.anatomy;
  A.stature_m = 1.63;
  A.skeleton = anatomy::skeleton_for(anatomy::BodyParameters{anatomy::Sex::Female, 1.63});
  A.joints_A = track::forward_kinematics(A.bind_pose, A.skeleton);
  s.subject.garments.push_back({"skin", {0.65f, 0.46f, 0.33f, 1.0f}, 0.0});
  const int frames = 3;
  for (int k = 0; k < frames; ++k) {
    core::BodyFrame f;
    f.timestamp_us = 33333LL * k;
    core::Body b;
    b.id = 72057594037927937ULL;
    for (int j = 0; j < core::kJointCount; ++j) {
      b.joints[static_cast<std::size_t>(j)].p_D = A.joints_A[j] + Eigen::Vector3d(0, 0, 2.5 + 0.01 * k);
    }
    f.bodies.push_back(b);
    s.truth.frames.push_back(f);
    s.poses.motion.push_back(k == 0 ? "neutral" : "t_pose");
    s.poses.held.push_back(k == 2);
    std::array<bool, core::kJointCount> hidden{};
    hidden[7] = k == 1;
    s.hidden.push_back(hidden);
    s.noise_log.swapped.push_back(false);
  }
  // The true anatomy's η on two of the frames (one region drew nothing: null).
  std::vector<kinect::TrueAnatomyEta> eta(frames);
  eta[0].body_index = 0.9968, eta[0].silhouette = 0.9990, eta[0].region = {0.9951, 1.0, 0.9866, 1.0, 1.0};
  eta[2].body_index = 0.9902, eta[2].silhouette = 0.9950;
  eta[2].region = {0.99, 0.98, std::numeric_limits<double>::quiet_NaN(), 1.0, 0.97};
  const std::string text = kinect::ground_truth_json(s, &eta);
  const fs::path file = seeds.work() / "ground_truth.json";
  fuzz::write_file(file, text);
  seeds.add("ground_truth_fuzz", "ground_truth", text, kinect::read_ground_truth(file));
}


// ---------------------------------------------------------------------------------------
// mkv_fuzz: selector byte + file; k4abt_fuzz: the JSON

// A calibration.json of plausible numbers (not a device's): the Azure Kinect layout.
std::string synthetic_k4a_calibration() {
  nlohmann::json camera_d = {
      {"Intrinsics", {{"ModelParameterCount", 14}, {"ModelType", "CALIBRATION_LensDistortionModelBrownConrady"},
                      {"ModelParameters", {0.51, 0.52, 0.49, 0.49, 0.55, -0.02, -0.003, 0.89, 0.086, -0.014, 0, 0, -7e-5, 2e-5}}}},
      {"Location", "CALIBRATION_CameraLocationD0"}, {"Purpose", "CALIBRATION_CameraPurposeDepth"},
      {"MetricRadius", 1.74}, {"Rt", {{"Rotation", {1, 0, 0, 0, 1, 0, 0, 0, 1}}, {"Translation", {0, 0, 0}}}},
      {"SensorHeight", 1024}, {"SensorWidth", 1024}};
  nlohmann::json camera_c = {
      {"Intrinsics", {{"ModelParameterCount", 14}, {"ModelType", "CALIBRATION_LensDistortionModelBrownConrady"},
                      {"ModelParameters", {0.5, 0.507, 0.478, 0.637, 0.33, -2.49, 1.45, 0.21, -2.3, 1.38, 0, 0, -1.3e-4, -1.6e-4}}}},
      {"Location", "CALIBRATION_CameraLocationPV0"}, {"Purpose", "CALIBRATION_CameraPurposePhotoVideo"},
      {"MetricRadius", 0},
      {"Rt", {{"Rotation", {1, 0.0012, -0.00045, -0.0011, 0.99628, 0.08616, 0.00055, -0.08616, 0.99628}},
              {"Translation", {-0.032, -0.0022, 0.0039}}}},
      {"SensorHeight", 3072}, {"SensorWidth", 4096}};
  return nlohmann::json{{"CalibrationInformation", {{"Cameras", {camera_d, camera_c}}}}}.dump();
}

// A two-capture colour-only recording (MJPG 1280 × 720, flat grey, low quality so it stays under
// libFuzzer's 64 kB) with the calibration attached, written with libavformat's Matroska muxer
// (V_MJPEG rather than the recorder's V_MS/VFW/FOURCC; both read as MJPEG). Empty on failure.
std::string small_k4a_mkv(const fs::path& file, const std::string& calibration) {
  std::vector<unsigned char> jpeg;
  cv::imencode(".jpg", cv::Mat(720, 1280, CV_8UC3, cv::Scalar(90, 120, 150)), jpeg, {cv::IMWRITE_JPEG_QUALITY, 10});
  AVFormatContext* out = nullptr;
  if (avformat_alloc_output_context2(&out, nullptr, "matroska", file.c_str()) < 0) return {};
  AVStream* colour = avformat_new_stream(out, nullptr);
  colour->codecpar->codec_type = AVMEDIA_TYPE_VIDEO;
  colour->codecpar->codec_id = AV_CODEC_ID_MJPEG;
  colour->codecpar->width = 1280;
  colour->codecpar->height = 720;
  colour->time_base = AVRational{1, 1000000};
  av_dict_set(&colour->metadata, "title", "COLOR", 0);
  av_dict_set(&colour->metadata, "K4A_COLOR_MODE", "MJPG_720P", 0);
  AVStream* att = avformat_new_stream(out, nullptr);
  att->codecpar->codec_type = AVMEDIA_TYPE_ATTACHMENT;
  att->codecpar->codec_id = AV_CODEC_ID_BIN_DATA;
  att->codecpar->extradata = static_cast<uint8_t*>(av_mallocz(calibration.size() + AV_INPUT_BUFFER_PADDING_SIZE));
  std::copy(calibration.begin(), calibration.end(), att->codecpar->extradata);
  att->codecpar->extradata_size = static_cast<int>(calibration.size());
  av_dict_set(&att->metadata, "filename", "calibration.json", 0);
  av_dict_set(&att->metadata, "mimetype", "application/octet-stream", 0);
  av_dict_set(&out->metadata, "K4A_START_OFFSET_NS", "200000000", 0);
  bool ok = avio_open(&out->pb, file.c_str(), AVIO_FLAG_WRITE) >= 0 && avformat_write_header(out, nullptr) >= 0;
  for (int k = 0; ok && k < 2; ++k) {
    AVPacket* p = av_packet_alloc();
    ok = av_new_packet(p, static_cast<int>(jpeg.size())) >= 0;
    if (ok) {
      std::copy(jpeg.begin(), jpeg.end(), p->data);
      p->stream_index = colour->index;
      p->pts = p->dts = av_rescale_q(33333 * k, AVRational{1, 1000000}, colour->time_base);
      p->flags |= AV_PKT_FLAG_KEY;
      ok = av_interleaved_write_frame(out, p) >= 0;
    }
    av_packet_free(&p);
  }
  if (ok) ok = av_write_trailer(out) >= 0;
  avio_closep(&out->pb);
  avformat_free_context(out);
  return ok ? read_bytes(file) : std::string();
}

void k4a_seeds(Seeds& seeds) {
  const std::string calibration = synthetic_k4a_calibration();
  seeds.add("mkv_fuzz", "calibration", std::string(1, '\1') + calibration,
            io::parse_k4a_calibration(calibration, "calibration.json"));
  const fs::path mkv = seeds.work() / "small.mkv";
  const std::string bytes = small_k4a_mkv(mkv, calibration);
  bool read = false;
  std::string why = "libavformat could not write it";
  if (!bytes.empty()) {
    auto reader = io::MkvReader::open_bytes(bytes, "small.mkv");
    io::MkvCapture c;
    read = reader.ok();
    why = reader.ok() ? "" : reader.error().message;
    for (int k = 0; read && k < 2; ++k) {
      auto more = reader->next(c);
      read = more.ok() && *more && c.colour.width == 1280;
      if (!more.ok()) why = more.error().message;
    }
  }
  seeds.add("mkv_fuzz", "colour_only", std::string(1, '\0') + bytes, read, why);
  // The body-tracking JSON: two frames, one body of 32 joints.
  nlohmann::json doc;
  doc["k4abt_sdk_version"] = "1.1.2";
  doc["frames"] = nlohmann::json::array();
  for (int f = 0; f < 2; ++f) {
    nlohmann::json body;
    body["body_id"] = 1;
    for (int j = 0; j < 32; ++j) {
      body["joint_positions"].push_back({10.0 * j - 150, -25.0 * j + 300, 2000.0 + j});
      body["joint_orientations"].push_back({1.0, 0.0, 0.0, 0.0});
    }
    doc["frames"].push_back({{"timestamp_usec", 200000 + 33333 * f}, {"frame_id", f}, {"num_bodies", 1}, {"bodies", {body}}});
  }
  const std::string text = doc.dump();
  seeds.add("k4abt_fuzz", "two_frames", text, io::parse_k4abt_json(text, "body_tracking.json"));
}

// osc_fuzz: datagrams, each after a 2-byte big-endian length, as the receiver gets them.
void osc_seeds(Seeds& seeds) {
  core::BodyFrame frame;
  frame.timestamp_us = 33333;
  core::Body body;
  body.id = 72057594037931101ull;
  for (int j = 0; j < core::kJointCount; ++j) {
    body.joints[j].p_D = {0.01 * j, 0.3 - 0.02 * j, 2.5};
    body.joints[j].state = core::TrackingState::Tracked;
  }
  frame.bodies = {body};
  auto pack = [](const std::vector<std::vector<std::uint8_t>>& datagrams) {
    std::string out;
    for (const auto& d : datagrams) {
      out += static_cast<char>(d.size() >> 8);
      out += static_cast<char>(d.size() & 0xff);
      out.append(d.begin(), d.end());
    }
    return out;
  };
  // Each seed is taken whole by the parser: every datagram decodes and every message parses.
  auto accepted = [](const std::vector<std::vector<std::uint8_t>>& datagrams) {
    for (const auto& d : datagrams) {
      auto ms = io::decode_osc_packet(d.data(), d.size());
      if (!ms) return false;
      for (const auto& m : *ms) {
        if (std::holds_alternative<io::OscParseError>(io::parse_osc_message(m, io::OscSchema::Auto))) return false;
      }
    }
    return true;
  };
  auto kinect = io::encode_kinectv2_frame(frame);
  auto compact = io::encode_compact_frame(frame, 1);
  compact.insert(compact.begin(), io::encode_compact_camera(core::kinect_v2_depth(), false));
  io::OscMessage joint{"/joint", "sifff", {{'s', 0, 0, "head"}, {'i', 1, 0, {}}, {'f', 0, 0.5, {}}, {'f', 0, 0.4, {}}, {'f', 0, 1.5, {}}}, 0};
  std::vector<std::vector<std::uint8_t>> osceleton = {*io::encode_osc_message(joint)};
  seeds.add("osc_fuzz", "kinectv2_frame", pack(kinect), accepted(kinect));
  seeds.add("osc_fuzz", "compact_frame", pack(compact), accepted(compact));
  seeds.add("osc_fuzz", "osceleton_joint", pack(osceleton), accepted(osceleton));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_seeds OUT   (writes OUT/<target>/<seed>)\n");
    return 2;
  }
  const fs::path out = argv[1];
  const fs::path work = fuzz::scratch() / "seeds";
  fs::create_directories(work);
  Seeds seeds(out, work);
  reader_seeds(seeds);
  recording_seeds(seeds);
  anatomy_seeds(seeds);
  ground_truth_seeds(seeds);
  k4a_seeds(seeds);
  osc_seeds(seeds);
  if (!seeds.ok()) {
    std::fprintf(stderr, "fuzz_seeds: a seed is not read by its reader (see above)\n");
    return 1;
  }
  return 0;
}
