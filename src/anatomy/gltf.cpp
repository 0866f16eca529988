#include "anatomirror/anatomy/gltf.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string_view>

#include <nlohmann/json.hpp>

#include "anatomirror/anatomy/import.hpp"
#include "anatomirror/anatomy/mesh_io.hpp"
#include "anatomirror/io/json_limits.hpp"
#include "gltf_detail.hpp"

namespace anatomirror::anatomy {
namespace {

namespace fs = std::filesystem;
using core::JointId;
using json = nlohmann::json;

constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kFloat = 5126;
constexpr int kUnsignedByte = 5121;
constexpr int kUnsignedInt = 5125;
constexpr int kFormatVersion = 1;
constexpr int kFirstJointNode = 1;  // node 0 is the A_to_gltf root

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The half turn about +y taking A (subject faces −z) to glTF (asset faces +z).
Eigen::Matrix3d R_gltf_A() { return Eigen::Vector3d(-1, 1, -1).asDiagonal(); }

json vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json quat_wxyz(const Eigen::Quaterniond& q) { return json::array({q.w(), q.x(), q.y(), q.z()}); }

class BinaryBuffer {
 public:
  /// Appends bytes at a 4-byte aligned offset as a new buffer view; returns its index.
  int add_view(const void* data, std::size_t bytes, int target, json& views) {
    while (bin_.size() % 4 != 0) bin_.push_back(0);
    const std::size_t offset = bin_.size();
    bin_.resize(offset + bytes);
    std::memcpy(bin_.data() + offset, data, bytes);
    json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
    if (target != 0) v["target"] = target;
    views.push_back(v);
    return static_cast<int>(views.size()) - 1;
  }
  std::vector<unsigned char>& bytes() { return bin_; }

 private:
  std::vector<unsigned char> bin_;
};

std::string base64(const std::vector<unsigned char>& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const std::uint32_t v = (in[i] << 16) | (in[i + 1] << 8) | in[i + 2];
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += k[v & 63];
  }
  if (i + 1 == in.size()) {
    const std::uint32_t v = in[i] << 16;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    const std::uint32_t v = (in[i] << 16) | (in[i + 1] << 8);
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

json model_extras(const AnatomyModel& m) {
  json lengths = json::array(), dirs = json::array(), ql = json::array(), qw = json::array(), angles = json::array(),
       joints = json::array();
  for (int j = 0; j < core::kJointCount; ++j) {
    lengths.push_back(m.skeleton.length_m[j]);
    dirs.push_back(vec(m.skeleton.rest_dir[j]));
    ql.push_back(quat_wxyz(m.bind_pose.q_local[j]));
    qw.push_back(quat_wxyz(m.bind_pose.q_world[j]));
    const auto& a = m.bind_pose.angles[j];
    angles.push_back(json::array({a.s1_deg, a.s2_deg, a.twist_deg}));
    joints.push_back(vec(m.joints_A[j]));
  }
  return {{"format", kFormatVersion},
          {"frame", "A: m, x subject's right, y up, z subject's back; root node A_to_gltf turns it to glTF"},
          {"sex", std::string(name(m.sex))},
          {"stature_m", m.stature_m},
          {"source", m.source},
          {"skeleton", {{"length_m", lengths}, {"rest_dir", dirs}, {"frames_used", m.skeleton.frames_used}}},
          {"bind_pose",
           {{"p_root", vec(m.bind_pose.p_root)},
            {"q_local_wxyz", ql},
            {"q_world_wxyz", qw},
            {"angles_deg", angles},
            {"violations", m.bind_pose.violations}}},
          {"joints_A", joints}};
}

std::array<double, 4> base_colour(System s) {
  switch (s) {
    case System::Skin: return {0.87, 0.70, 0.60, 1.0};
    case System::Bone: return {0.92, 0.89, 0.80, 1.0};
    case System::Muscle: return {0.68, 0.18, 0.16, 1.0};
    case System::Organ: return {0.80, 0.42, 0.45, 1.0};
  }
  return {1, 1, 1, 1};
}

}  // namespace

Status write_gltf(const AnatomyModel& model, const std::string& path) {
  const std::string ext = lower(fs::path(path).extension().string());
  if (ext != ".glb" && ext != ".gltf") {
    return make_error(path, ": unknown glTF extension '", ext, "' (expected .glb or .gltf)");
  }
  for (const Structure& s : model.structures) {
    if (Status st = s.mesh.validate(); !st) return make_error(path, ": structure '", s.name, "': ", st.error().message);
    if (!s.weights.empty() && s.weights.size() != s.mesh.positions.size()) {
      return make_error(path, ": structure '", s.name, "': ", s.weights.size(), " weight sets for ",
                        s.mesh.positions.size(), " vertices");
    }
  }
  json doc;
  doc["asset"] = {{"version", "2.0"},
                  {"generator", std::string("anatomirror ") + ANATOMIRROR_VERSION},
                  {"extras", {{"anatomirror", model_extras(model)}}}};
  json nodes = json::array(), meshes = json::array(), accessors = json::array(), views = json::array();
  BinaryBuffer buffer;

  // Root and joints.
  const Eigen::Quaterniond q_root(R_gltf_A());
  nodes.push_back({{"name", "A_to_gltf"}, {"rotation", {q_root.x(), q_root.y(), q_root.z(), q_root.w()}}});
  nodes[0]["children"] = json::array({kFirstJointNode + core::index(JointId::SpineBase)});
  std::array<Eigen::Isometry3d, core::kJointCount> X_AJ;
  for (int j = 0; j < core::kJointCount; ++j) X_AJ[j] = bind_frame(model, core::joint_at(j));
  for (int j = 0; j < core::kJointCount; ++j) {
    const JointId id = core::joint_at(j);
    const auto p = core::parent(id);
    const Eigen::Isometry3d X_PJ = p ? Eigen::Isometry3d(X_AJ[core::index(*p)].inverse() * X_AJ[j]) : X_AJ[j];
    const Eigen::Quaterniond q(X_PJ.linear());
    json n = {{"name", std::string(core::joint_name(id))},
              {"translation", vec(X_PJ.translation())},
              {"rotation", {q.x(), q.y(), q.z(), q.w()}}};
    json children = json::array();
    for (int c = 0; c < core::kJointCount; ++c) {
      if (core::parent(core::joint_at(c)) == id) children.push_back(kFirstJointNode + c);
    }
    if (!children.empty()) n["children"] = children;
    nodes.push_back(n);
  }
  // Inverse bind matrices, column-major.
  std::vector<float> ibm;
  for (int j = 0; j < core::kJointCount; ++j) {
    const Eigen::Matrix4f M = X_AJ[j].inverse().matrix().cast<float>();
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) ibm.push_back(M(r, c));
  }
  const int ibm_view = buffer.add_view(ibm.data(), ibm.size() * sizeof(float), 0, views);
  accessors.push_back({{"bufferView", ibm_view}, {"componentType", kFloat}, {"count", core::kJointCount}, {"type", "MAT4"}});
  json skin = {{"name", "kinect_v2_skeleton"},
               {"inverseBindMatrices", static_cast<int>(accessors.size()) - 1},
               {"skeleton", kFirstJointNode + core::index(JointId::SpineBase)},
               {"joints", json::array()}};
  for (int j = 0; j < core::kJointCount; ++j) skin["joints"].push_back(kFirstJointNode + j);

  json materials = json::array();
  for (int s = 0; s < kSystemCount; ++s) {
    const auto c = base_colour(static_cast<System>(s));
    materials.push_back({{"name", std::string(name(static_cast<System>(s)))},
                         {"pbrMetallicRoughness", {{"baseColorFactor", c}, {"metallicFactor", 0.0}, {"roughnessFactor", 0.7}}},
                         {"doubleSided", false}});
  }

  for (const Structure& s : model.structures) {
    json n = {{"name", s.name},
              {"extras",
               {{"system", std::string(name(s.system))},
                {"side", std::string(name(s.side))},
                {"region", std::string(name(s.region))},
                {"segment", std::string(core::joint_name(s.segment))},
                {"rigid", s.rigid},
                {"fma_id", s.fma_id},
                {"rigged", !s.weights.empty()}}}};
    const Mesh& m = s.mesh;
    if (!m.positions.empty() && !m.triangles.empty()) {
      json attributes;
      Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
      for (const auto& p : m.positions) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      int v = buffer.add_view(m.positions.data()->data(), m.positions.size() * 3 * sizeof(float), kArrayBuffer, views);
      accessors.push_back({{"bufferView", v}, {"componentType", kFloat}, {"count", m.positions.size()}, {"type", "VEC3"},
                           {"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}});
      attributes["POSITION"] = accessors.size() - 1;
      if (m.normals.size() == m.positions.size()) {
        v = buffer.add_view(m.normals.data()->data(), m.normals.size() * 3 * sizeof(float), kArrayBuffer, views);
        accessors.push_back({{"bufferView", v}, {"componentType", kFloat}, {"count", m.normals.size()}, {"type", "VEC3"}});
        attributes["NORMAL"] = accessors.size() - 1;
      }
      std::vector<std::uint8_t> joints(m.positions.size() * 4, 0);
      std::vector<float> weights(m.positions.size() * 4, 0.0f);
      for (std::size_t i = 0; i < m.positions.size(); ++i) {
        if (s.weights.empty()) {
          joints[4 * i] = static_cast<std::uint8_t>(core::index(s.segment));
          weights[4 * i] = 1.0f;
        } else {
          for (int k = 0; k < kMaxInfluences; ++k) {
            joints[4 * i + k] = s.weights[i].joint[k];
            weights[4 * i + k] = s.weights[i].weight[k];
          }
        }
      }
      v = buffer.add_view(joints.data(), joints.size(), kArrayBuffer, views);
      accessors.push_back({{"bufferView", v}, {"componentType", kUnsignedByte}, {"count", m.positions.size()}, {"type", "VEC4"}});
      attributes["JOINTS_0"] = accessors.size() - 1;
      v = buffer.add_view(weights.data(), weights.size() * sizeof(float), kArrayBuffer, views);
      accessors.push_back({{"bufferView", v}, {"componentType", kFloat}, {"count", m.positions.size()}, {"type", "VEC4"}});
      attributes["WEIGHTS_0"] = accessors.size() - 1;
      if (!s.vertex_region.empty()) {
        // Application attribute (leading underscore, glTF 2.0 §3.7.2.1); float keeps 4-byte elements.
        std::vector<float> region(s.vertex_region.begin(), s.vertex_region.end());
        region.resize(m.positions.size(), static_cast<float>(s.region));
        v = buffer.add_view(region.data(), region.size() * sizeof(float), kArrayBuffer, views);
        accessors.push_back({{"bufferView", v}, {"componentType", kFloat}, {"count", region.size()}, {"type", "SCALAR"}});
        attributes["_REGION"] = accessors.size() - 1;
      }
      v = buffer.add_view(m.triangles.data()->data(), m.triangles.size() * 3 * sizeof(std::uint32_t), kElementArrayBuffer, views);
      accessors.push_back({{"bufferView", v}, {"componentType", kUnsignedInt}, {"count", m.triangles.size() * 3}, {"type", "SCALAR"}});
      const std::size_t indices = accessors.size() - 1;
      meshes.push_back({{"name", s.name},
                        {"primitives", json::array({{{"attributes", attributes}, {"indices", indices}, {"mode", 4},
                                                     {"material", static_cast<int>(s.system)}}})}});
      n["mesh"] = meshes.size() - 1;
      n["skin"] = 0;
    }
    nodes[0]["children"].push_back(nodes.size());
    nodes.push_back(n);
  }

  doc["scene"] = 0;
  doc["scenes"] = json::array({{{"name", model.source}, {"nodes", json::array({0})}}});
  doc["nodes"] = nodes;
  if (!meshes.empty()) doc["meshes"] = meshes;
  doc["materials"] = materials;
  doc["skins"] = json::array({skin});
  doc["accessors"] = accessors;
  doc["bufferViews"] = views;
  std::vector<unsigned char>& bin = buffer.bytes();
  while (bin.size() % 4 != 0) bin.push_back(0);
  json buf = {{"byteLength", bin.size()}};
  if (ext == ".gltf") buf["uri"] = "data:application/octet-stream;base64," + base64(bin);
  doc["buffers"] = json::array({buf});

  std::ofstream out(path, std::ios::binary);
  if (!out) return make_error(path, ": cannot open for writing");
  if (ext == ".gltf") {
    out << doc.dump(1);
  } else {
    std::string text = doc.dump();
    while (text.size() % 4 != 0) text.push_back(' ');
    auto u32 = [&out](std::uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
    const std::uint32_t total = 12 + 8 + static_cast<std::uint32_t>(text.size()) + 8 + static_cast<std::uint32_t>(bin.size());
    u32(0x46546C67u);  // "glTF"
    u32(2);
    u32(total);
    u32(static_cast<std::uint32_t>(text.size()));
    u32(0x4E4F534Au);  // "JSON"
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    u32(static_cast<std::uint32_t>(bin.size()));
    u32(0x004E4942u);  // "BIN\0"
    out.write(reinterpret_cast<const char*>(bin.data()), static_cast<std::streamsize>(bin.size()));
  }
  if (!out) return make_error(path, ": write failed");
  return {};
}

namespace detail {

namespace {
bool skip_image(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
  return true;  // meshes only: never decode textures
}
}  // namespace


Status load_gltf(const std::string& path, tinygltf::Model* model) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return make_error(path, ": no such file");
  if (fs::file_size(path, ec) == 0) return make_error(path, ": empty file");
  const std::string ext = lower(fs::path(path).extension().string());
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&skip_image, nullptr);
  loader.SetStoreOriginalJSONForExtrasAndExtensions(true);
  std::string err, warn;
  bool ok = false;
  try {
    if (ext == ".glb") {
      std::ifstream in(path, std::ios::binary);
      std::vector<unsigned char> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (data.size() < 20) return make_error(path, ": ", data.size(), " bytes, too short for a GLB (20-byte headers)");
      if (std::memcmp(data.data(), "glTF", 4) != 0) return make_error(path, ": not a GLB file (magic is not 'glTF')");
      std::uint32_t length = 0;
      std::memcpy(&length, data.data() + 8, 4);
      if (length > data.size()) {
        return make_error(path, ": GLB header says ", length, " bytes but the file has ", data.size(), " (truncated?)");
      }
      std::uint32_t json_length = 0;  // the first chunk, JSON, follows the 12-byte header
      std::memcpy(&json_length, data.data() + 12, 4);
      const std::string_view json_text(reinterpret_cast<const char*>(data.data()) + 20,
                                       std::min<std::size_t>(json_length, data.size() - 20));
      if (Status s = io::check_json_depth(json_text, path); !s) return s;
      ok = loader.LoadBinaryFromMemory(model, &err, &warn, data.data(), static_cast<unsigned>(data.size()),
                                       fs::path(path).parent_path().string());
    } else if (ext == ".gltf") {
      std::ifstream in(path, std::ios::binary);
      const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (Status s = io::check_json_depth(text, path); !s) return s;
      ok = loader.LoadASCIIFromString(model, &err, &warn, text.data(), static_cast<unsigned>(text.size()),
                                      fs::path(path).parent_path().string());
    } else {
      return make_error(path, ": unknown glTF extension '", ext, "' (expected .gltf or .glb)");
    }
  } catch (const std::exception& e) {
    return make_error(path, ": glTF parser failed: ", e.what());
  }
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    return make_error(path, ": ", err.empty() ? std::string("cannot parse glTF") : err);
  }
  for (std::size_t b = 0; b < model->buffers.size(); ++b) {
    if (model->buffers[b].data.empty() && !model->accessors.empty()) {
      return make_error(path, ": buffer ", b, " has no data");
    }
  }
  return {};
}

namespace {
int component_size(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT: case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT: case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    case TINYGLTF_COMPONENT_TYPE_DOUBLE: return 8;
    default: return 0;
  }
}

int type_width(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
  }
}

double component(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: { std::int8_t v; std::memcpy(&v, p, 1); return normalized ? std::max(v / 127.0, -1.0) : v; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: { std::uint8_t v; std::memcpy(&v, p, 1); return normalized ? v / 255.0 : v; }
    case TINYGLTF_COMPONENT_TYPE_SHORT: { std::int16_t v; std::memcpy(&v, p, 2); return normalized ? std::max(v / 32767.0, -1.0) : v; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { std::uint16_t v; std::memcpy(&v, p, 2); return normalized ? v / 65535.0 : v; }
    case TINYGLTF_COMPONENT_TYPE_INT: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    case TINYGLTF_COMPONENT_TYPE_FLOAT: { float v; std::memcpy(&v, p, 4); return v; }
    case TINYGLTF_COMPONENT_TYPE_DOUBLE: { double v; std::memcpy(&v, p, 8); return v; }
    default: return 0;
  }
}
}  // namespace

Status read_accessor(const tinygltf::Model& model, int index, int components, const std::string& path,
                     std::vector<double>* out) {
  out->clear();
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) {
    return make_error(path, ": accessor ", index, " does not exist (", model.accessors.size(), " accessors)");
  }
  const tinygltf::Accessor& a = model.accessors[index];
  const int width = type_width(a.type), csize = component_size(a.componentType);
  if (width != components) {
    return make_error(path, ": accessor ", index, " has ", width, " components per element, expected ", components);
  }
  if (csize == 0) return make_error(path, ": accessor ", index, " has unknown component type ", a.componentType);
  if (a.bufferView < 0 || a.bufferView >= static_cast<int>(model.bufferViews.size())) {
    return make_error(path, ": accessor ", index, " refers to buffer view ", a.bufferView, " of ", model.bufferViews.size(),
                      " (sparse or missing data is not supported)");
  }
  const tinygltf::BufferView& v = model.bufferViews[a.bufferView];
  if (v.buffer < 0 || v.buffer >= static_cast<int>(model.buffers.size())) {
    return make_error(path, ": buffer view ", a.bufferView, " refers to buffer ", v.buffer, " of ", model.buffers.size());
  }
  const std::vector<unsigned char>& data = model.buffers[v.buffer].data;
  const std::size_t elem = static_cast<std::size_t>(width) * csize;
  const std::size_t stride = v.byteStride > 0 ? v.byteStride : elem;
  const std::size_t count = a.count;
  if (count == 0) return {};
  const std::size_t start = v.byteOffset + a.byteOffset;
  // Offsets, lengths and count come from the file: compared without a sum or product that can
  // wrap (a count near 2^64 / 3 wrapped them, passed, and wrote past `out`: found reviewing what
  // fuzz/anatomy_fuzz drives, reproduced through it). View inside the buffer, last element inside the view.
  const bool fits = v.byteOffset <= data.size() && v.byteLength <= data.size() - v.byteOffset &&
                    a.byteOffset <= v.byteLength && elem <= v.byteLength - a.byteOffset &&
                    count - 1 <= (v.byteLength - a.byteOffset - elem) / stride;
  if (!fits) {
    return make_error(path, ": accessor ", index, " (", count, " elements of ", elem, " bytes) runs past the end of buffer view ",
                      a.bufferView, " (", v.byteLength, " bytes) or buffer ", v.buffer, " (", data.size(), " bytes)");
  }
  out->resize(count * components);
  for (std::size_t i = 0; i < count; ++i) {
    const unsigned char* p = data.data() + start + stride * i;
    for (int k = 0; k < components; ++k) (*out)[i * components + k] = component(p + k * csize, a.componentType, a.normalized);
  }
  return {};
}

Status read_indices(const tinygltf::Model& model, int index, const std::string& path, std::vector<std::uint32_t>* out) {
  std::vector<double> v;
  if (Status s = read_accessor(model, index, 1, path, &v); !s) return s;
  const int type = model.accessors[index].componentType;
  if (type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
      type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
    return make_error(path, ": index accessor ", index, " has component type ", type, ", expected an unsigned integer");
  }
  out->resize(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) (*out)[i] = static_cast<std::uint32_t>(v[i]);
  return {};
}

}  // namespace detail

namespace {

// Reads numbers out of our extras with a message naming the field.
struct ExtrasReader {
  std::string path;
  Status status;

  const json* field(const json& o, const char* key, const char* where) {
    if (!status) return nullptr;
    if (!o.is_object() || !o.contains(key)) {
      status = make_error(path, ": ", where, ": missing '", key, "'");
      return nullptr;
    }
    return &o.at(key);
  }
  double number(const json& o, const char* key, const char* where) {
    const json* f = field(o, key, where);
    if (!f) return 0;
    if (!f->is_number()) {
      status = make_error(path, ": ", where, ".", key, " = ", f->dump(), ", expected a number");
      return 0;
    }
    return f->get<double>();
  }
  // A number that fits an int, checked before the cast: a bare cast of a larger double is
  // undefined behaviour (e.g. frames_used = 1e300; reproduced through fuzz/anatomy_fuzz).
  int integer(const json& o, const char* key, const char* where) {
    const double v = number(o, key, where);
    if (!status) return 0;
    if (!(v > std::numeric_limits<int>::min() - 1.0 && v < std::numeric_limits<int>::max() + 1.0)) {
      status = make_error(path, ": ", where, ".", key, " = ", v, ", expected an integer");
      return 0;
    }
    return static_cast<int>(v);
  }
  std::string text(const json& o, const char* key, const char* where) {
    const json* f = field(o, key, where);
    if (!f) return {};
    if (!f->is_string()) {
      status = make_error(path, ": ", where, ".", key, " = ", f->dump(), ", expected a string");
      return {};
    }
    return f->get<std::string>();
  }
  // An array of `n` arrays of `w` numbers.
  std::vector<double> table(const json& o, const char* key, const char* where, std::size_t n, std::size_t w) {
    const json* f = field(o, key, where);
    std::vector<double> out;
    if (!f) return out;
    if (!f->is_array() || f->size() != n) {
      status = make_error(path, ": ", where, ".", key, ": expected an array of ", n, " entries");
      return out;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const json& e = (*f)[i];
      if (w == 1) {
        if (!e.is_number()) {
          status = make_error(path, ": ", where, ".", key, "[", i, "] = ", e.dump(), ", expected a number");
          return {};
        }
        out.push_back(e.get<double>());
        continue;
      }
      if (!e.is_array() || e.size() != w) {
        status = make_error(path, ": ", where, ".", key, "[", i, "] = ", e.dump(), ", expected ", w, " numbers");
        return {};
      }
      for (std::size_t k = 0; k < w; ++k) {
        if (!e[k].is_number()) {
          status = make_error(path, ": ", where, ".", key, "[", i, "][", k, "] = ", e[k].dump(), ", expected a number");
          return {};
        }
        out.push_back(e[k].get<double>());
      }
    }
    return out;
  }
};

json parse_extras(const std::string& s) {
  if (s.empty()) return json();
  try {
    return json::parse(s);
  } catch (const json::exception&) {
    return json();
  }
}

Status read_model_extras(const json& ex, const std::string& path, AnatomyModel* m) {
  ExtrasReader r{path, {}};
  const char* where = "asset.extras.anatomirror";
  const int format = r.integer(ex, "format", where);
  if (r.status && format != kFormatVersion) {
    return make_error(path, ": ", where, ".format = ", format, ", this build reads format ", kFormatVersion);
  }
  const std::string sex = r.text(ex, "sex", where);
  m->stature_m = r.number(ex, "stature_m", where);
  m->source = r.text(ex, "source", where);
  if (!r.status) return r.status;
  if (auto s = parse_sex(sex)) {
    m->sex = *s;
  } else {
    return make_error(path, ": ", where, ".sex = '", sex, "', expected f or m");
  }
  const json* sk = r.field(ex, "skeleton", where);
  const json* bp = r.field(ex, "bind_pose", where);
  if (!r.status) return r.status;
  const auto lengths = r.table(*sk, "length_m", "skeleton", core::kJointCount, 1);
  const auto dirs = r.table(*sk, "rest_dir", "skeleton", core::kJointCount, 3);
  m->skeleton.frames_used = r.integer(*sk, "frames_used", "skeleton");
  const auto p_root = r.table(*bp, "p_root", "bind_pose", 3, 1);
  const auto ql = r.table(*bp, "q_local_wxyz", "bind_pose", core::kJointCount, 4);
  const auto qw = r.table(*bp, "q_world_wxyz", "bind_pose", core::kJointCount, 4);
  const auto angles = r.table(*bp, "angles_deg", "bind_pose", core::kJointCount, 3);
  m->bind_pose.violations = r.integer(*bp, "violations", "bind_pose");
  const auto joints = r.table(ex, "joints_A", where, core::kJointCount, 3);
  if (!r.status) return r.status;
  m->bind_pose.p_root = Eigen::Vector3d(p_root[0], p_root[1], p_root[2]);
  for (int j = 0; j < core::kJointCount; ++j) {
    m->skeleton.length_m[j] = lengths[j];
    m->skeleton.rest_dir[j] = Eigen::Vector3d(dirs[3 * j], dirs[3 * j + 1], dirs[3 * j + 2]);
    m->bind_pose.q_local[j] = Eigen::Quaterniond(ql[4 * j], ql[4 * j + 1], ql[4 * j + 2], ql[4 * j + 3]);
    m->bind_pose.q_world[j] = Eigen::Quaterniond(qw[4 * j], qw[4 * j + 1], qw[4 * j + 2], qw[4 * j + 3]);
    m->bind_pose.angles[j] = {angles[3 * j], angles[3 * j + 1], angles[3 * j + 2]};
    m->joints_A[j] = Eigen::Vector3d(joints[3 * j], joints[3 * j + 1], joints[3 * j + 2]);
  }
  return {};
}

Status read_structure(const tinygltf::Model& g, const tinygltf::Node& node, const json& ex, const std::string& path,
                      Structure* s) {
  ExtrasReader r{path, {}};
  const std::string where = "node '" + node.name + "' extras";
  const std::string system = r.text(ex, "system", where.c_str());
  const std::string side = r.text(ex, "side", where.c_str());
  const std::string region = r.text(ex, "region", where.c_str());
  const std::string segment = r.text(ex, "segment", where.c_str());
  s->fma_id = r.text(ex, "fma_id", where.c_str());
  const json* rigid = r.field(ex, "rigid", where.c_str());
  const json* rigged = r.field(ex, "rigged", where.c_str());
  if (!r.status) return r.status;
  s->name = node.name;
  auto sy = parse_system(system);
  auto si = parse_side(side);
  auto re = parse_region(region);
  auto se = core::joint_from_name(segment);
  if (!sy) return make_error(path, ": ", where, ".system = '", system, "', expected skin, bone, muscle or organ");
  if (!si) return make_error(path, ": ", where, ".side = '", side, "', expected none, left or right");
  if (!re) return make_error(path, ": ", where, ".region = '", region, "', expected a region name (e.g. head_torso)");
  if (!se) return make_error(path, ": ", where, ".segment = '", segment, "', expected a Kinect joint name");
  if (!rigid->is_boolean() || !rigged->is_boolean()) return make_error(path, ": ", where, ": rigid and rigged must be true/false");
  s->system = *sy;
  s->side = *si;
  s->region = *re;
  s->segment = *se;
  s->rigid = rigid->get<bool>();
  if (node.mesh < 0) return {};
  if (node.mesh >= static_cast<int>(g.meshes.size())) {
    return make_error(path, ": node '", node.name, "' refers to mesh ", node.mesh, " of ", g.meshes.size());
  }
  const tinygltf::Mesh& gm = g.meshes[node.mesh];
  if (gm.primitives.size() != 1) {
    return make_error(path, ": mesh '", gm.name, "' has ", gm.primitives.size(), " primitives, expected 1");
  }
  const tinygltf::Primitive& prim = gm.primitives[0];
  auto attr = [&](const char* key) {
    auto it = prim.attributes.find(key);
    return it == prim.attributes.end() ? -1 : it->second;
  };
  std::vector<double> pos, nrm, jnt, wts;
  std::vector<std::uint32_t> idx;
  if (attr("POSITION") < 0) return make_error(path, ": mesh '", gm.name, "' has no POSITION");
  if (Status st = detail::read_accessor(g, attr("POSITION"), 3, path, &pos); !st) return st;
  if (attr("NORMAL") >= 0) {
    if (Status st = detail::read_accessor(g, attr("NORMAL"), 3, path, &nrm); !st) return st;
  }
  if (Status st = detail::read_accessor(g, attr("JOINTS_0"), 4, path, &jnt); !st) return st;
  if (Status st = detail::read_accessor(g, attr("WEIGHTS_0"), 4, path, &wts); !st) return st;
  if (Status st = detail::read_indices(g, prim.indices, path, &idx); !st) return st;
  const std::size_t n = pos.size() / 3;
  if (attr("_REGION") >= 0) {
    std::vector<double> region;
    if (Status st = detail::read_accessor(g, attr("_REGION"), 1, path, &region); !st) return st;
    if (region.size() != n) return make_error(path, ": mesh '", gm.name, "': _REGION count ", region.size(), " for ", n, " vertices");
    for (double r : region) {
      if (!(r >= 0 && r < kRegionCount)) return make_error(path, ": mesh '", gm.name, "': _REGION value ", r, ", expected 0..4");
      s->vertex_region.push_back(static_cast<std::uint8_t>(r));
    }
  }
  if ((!nrm.empty() && nrm.size() != 3 * n) || jnt.size() != 4 * n || wts.size() != 4 * n || idx.size() % 3 != 0) {
    return make_error(path, ": mesh '", gm.name, "': attribute counts disagree with POSITION (", n, " vertices)");
  }
  for (std::size_t i = 0; i < n; ++i) {
    s->mesh.positions.emplace_back(static_cast<float>(pos[3 * i]), static_cast<float>(pos[3 * i + 1]), static_cast<float>(pos[3 * i + 2]));
    if (!nrm.empty()) {
      s->mesh.normals.emplace_back(static_cast<float>(nrm[3 * i]), static_cast<float>(nrm[3 * i + 1]), static_cast<float>(nrm[3 * i + 2]));
    }
  }
  for (std::size_t i = 0; i < idx.size(); i += 3) {
    for (int k = 0; k < 3; ++k) {
      if (idx[i + k] >= n) return make_error(path, ": mesh '", gm.name, "': index ", idx[i + k], " of ", n, " vertices");
    }
    s->mesh.triangles.push_back({idx[i], idx[i + 1], idx[i + 2]});
  }
  if (rigged->get<bool>()) {
    s->weights.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      for (int k = 0; k < kMaxInfluences; ++k) {
        const double j = jnt[4 * i + k];
        if (j < 0 || j >= core::kJointCount) {
          return make_error(path, ": mesh '", gm.name, "': vertex ", i, " names joint ", j, ", expected 0..24");
        }
        s->weights[i].joint[k] = static_cast<std::uint8_t>(j);
        s->weights[i].weight[k] = static_cast<float>(wts[4 * i + k]);
      }
    }
  }
  return {};
}

}  // namespace

Result<AnatomyModel> read_gltf(const std::string& path) {
  tinygltf::Model g;
  if (Status s = detail::load_gltf(path, &g); !s) return s.error();
  const json asset_extras = parse_extras(g.asset.extras_json_string);
  AnatomyModel model;
  if (asset_extras.is_object() && asset_extras.contains("anatomirror")) {
    if (Status s = read_model_extras(asset_extras.at("anatomirror"), path, &model); !s) return s.error();
    for (const tinygltf::Node& node : g.nodes) {
      const json ex = parse_extras(node.extras_json_string);
      if (!ex.is_object() || !ex.contains("system")) continue;
      Structure s;
      if (Status st = read_structure(g, node, ex, path, &s); !st) return st.error();
      model.structures.push_back(std::move(s));
    }
    return model;
  }
  // Foreign file: meshes in glTF world axes → A, classified by name.
  auto pieces = read_gltf_meshes(path);
  if (!pieces) return pieces.error();
  Eigen::Affine3d X = Eigen::Affine3d::Identity();
  X.linear() = R_gltf_A().transpose();
  model.source = path;
  for (NamedMesh& piece : *pieces) {
    Structure s;
    s.name = piece.name;
    const StructureClass c = classify_structure(piece.name);
    s.system = c.system.value_or(System::Organ);
    s.side = c.side;
    s.segment = c.segment.value_or(JointId::SpineBase);
    s.region = region_of(s.segment);
    s.rigid = s.system == System::Bone;
    transform_mesh(piece.mesh, X);
    s.mesh = std::move(piece.mesh);
    model.structures.push_back(std::move(s));
  }
  return model;
}

}  // namespace anatomirror::anatomy
