#include "anatomirror/anatomy/mesh_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <utility>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <unordered_map>

#define TINYOBJLOADER_IMPLEMENTATION
#include <tiny_obj_loader.h>

#include "gltf_detail.hpp"

namespace anatomirror::anatomy {
namespace {

namespace fs = std::filesystem;

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

Status check_readable(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return make_error(path, ": no such file");
  if (fs::is_directory(path, ec)) return make_error(path, ": is a folder, expected a mesh file");
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(path, ": cannot open for reading");
  return {};
}

// Welds identical positions (exact float equality) so STL triangle soups share vertices.
struct PositionKey {
  std::size_t operator()(const Eigen::Vector3f& p) const {
    std::uint32_t b[3];
    std::memcpy(b, p.data(), sizeof b);
    std::size_t h = b[0];
    h = h * 1000003u ^ b[1];
    h = h * 1000003u ^ b[2];
    return h;
  }
};
struct PositionEq {
  bool operator()(const Eigen::Vector3f& a, const Eigen::Vector3f& b) const { return a == b; }
};

class Welder {
 public:
  explicit Welder(Mesh* mesh) : mesh_(mesh) {}
  std::uint32_t add(const Eigen::Vector3f& p) {
    auto [it, inserted] = index_.try_emplace(p, static_cast<std::uint32_t>(mesh_->positions.size()));
    if (inserted) mesh_->positions.push_back(p);
    return it->second;
  }
  void triangle(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c) {
    std::array<std::uint32_t, 3> t{add(a), add(b), add(c)};
    if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) mesh_->triangles.push_back(t);
  }

 private:
  Mesh* mesh_;
  std::unordered_map<Eigen::Vector3f, std::uint32_t, PositionKey, PositionEq> index_;
};

Result<Mesh> read_stl_binary(const std::string& path, const std::vector<char>& data) {
  std::uint32_t n = 0;
  std::memcpy(&n, data.data() + 80, 4);
  Mesh mesh;
  Welder weld(&mesh);
  for (std::uint32_t i = 0; i < n; ++i) {
    const char* rec = data.data() + 84 + 50 * static_cast<std::size_t>(i);
    float v[12];
    std::memcpy(v, rec, sizeof v);
    for (int k = 0; k < 12; ++k) {
      if (!std::isfinite(v[k])) {
        return make_error(path, ": byte offset ", 84 + 50 * static_cast<std::size_t>(i), ": triangle ", i,
                          " has a non-finite coordinate");
      }
    }
    weld.triangle({v[3], v[4], v[5]}, {v[6], v[7], v[8]}, {v[9], v[10], v[11]});
  }
  return mesh;
}

Result<Mesh> read_stl_ascii(const std::string& path, const std::vector<char>& data) {
  std::istringstream in(std::string(data.begin(), data.end()));
  std::string line;
  int line_no = 0;
  Mesh mesh;
  Welder weld(&mesh);
  std::vector<Eigen::Vector3f> corners;
  bool in_loop = false, saw_end = false;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string word;
    if (!(ls >> word)) continue;
    word = lower(word);
    if (word == "solid" || word == "facet" || word == "endfacet") {
      if (word == "facet" && in_loop) return make_error(path, ":", line_no, ": 'facet' inside an open loop");
      continue;
    }
    if (word == "endsolid") {
      saw_end = true;
      break;
    }
    if (word == "outer") {
      in_loop = true;
      corners.clear();
    } else if (word == "vertex") {
      if (!in_loop) return make_error(path, ":", line_no, ": 'vertex' outside an 'outer loop'");
      Eigen::Vector3f p;
      std::string xs[3];
      if (!(ls >> xs[0] >> xs[1] >> xs[2])) {
        return make_error(path, ":", line_no, ": 'vertex' needs 3 coordinates: '", line, "'");
      }
      for (int k = 0; k < 3; ++k) {
        char* end = nullptr;
        p[k] = std::strtof(xs[k].c_str(), &end);
        if (end == xs[k].c_str() || *end != '\0' || !std::isfinite(p[k])) {
          return make_error(path, ":", line_no, ": bad coordinate '", xs[k], "'");
        }
      }
      corners.push_back(p);
    } else if (word == "endloop") {
      if (corners.size() != 3) {
        return make_error(path, ":", line_no, ": loop has ", corners.size(), " vertices, expected 3");
      }
      weld.triangle(corners[0], corners[1], corners[2]);
      in_loop = false;
    } else {
      return make_error(path, ":", line_no, ": unexpected '", word, "' in an ASCII STL");
    }
  }
  if (in_loop) return make_error(path, ":", line_no, ": file ends inside a facet");
  if (!saw_end) return make_error(path, ":", line_no, ": no 'endsolid' (truncated ASCII STL?)");
  return mesh;
}

// Turns every `vw` record of OBJ text into a comment, recognising lines and records exactly as
// tinyobjloader does (lines end at LF, CR or CRLF; spaces and tabs before the keyword).
void blank_vertex_weights(std::string& text) {
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
    if (i + 2 < text.size() && text[i] == 'v' && text[i + 1] == 'w' && (text[i + 2] == ' ' || text[i + 2] == '\t')) {
      text[i] = '#';
    }
    while (i < text.size() && text[i] != '\n' && text[i] != '\r') ++i;
    ++i;  // past LF or CR (a CRLF's LF then starts an empty line)
  }
}

// tinyobjloader's number parser adds an exponent's last digit without an overflow check:
// `1e-2147483649` is signed overflow (tiny_obj_loader.h:980, found by fuzz/anatomy_fuzz). An
// exponent beyond int becomes all nines, which it refuses before the last digit, as it already
// refuses every exponent of more digits (the number then reads as 0, its default).
void defuse_exponents(std::string& text) {
  auto digit = [](char c) { return c >= '0' && c <= '9'; };
  for (std::size_t i = 1; i < text.size(); ++i) {
    if ((text[i] != 'e' && text[i] != 'E') || !(digit(text[i - 1]) || text[i - 1] == '.')) continue;
    std::size_t first = i + 1;
    if (first < text.size() && (text[first] == '+' || text[first] == '-')) ++first;
    std::size_t end = first;
    std::uint64_t value = 0;
    bool beyond_int = false;
    for (; end < text.size() && digit(text[end]); ++end) {
      if (beyond_int) continue;
      value = value * 10 + static_cast<std::uint64_t>(text[end] - '0');
      beyond_int = value > static_cast<std::uint64_t>(std::numeric_limits<int>::max());
    }
    if (beyond_int) std::fill(text.begin() + static_cast<std::ptrdiff_t>(first), text.begin() + static_cast<std::ptrdiff_t>(end), '9');
    i = end > i ? end - 1 : i;
  }
}

}  // namespace

Result<Mesh> read_stl(const std::string& path) {
  if (Status s = check_readable(path); !s) return s.error();
  std::ifstream in(path, std::ios::binary);
  std::vector<char> data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (data.empty()) return make_error(path, ": empty file");
  Result<Mesh> mesh = make_error(path, ": not an STL file");
  std::uint32_t n = 0;
  if (data.size() >= 84) std::memcpy(&n, data.data() + 80, 4);
  const bool binary = data.size() >= 84 && data.size() == 84 + 50 * static_cast<std::uint64_t>(n);
  if (binary) {
    mesh = read_stl_binary(path, data);
  } else if (data.size() >= 5 && lower(std::string(data.data(), 5)) == "solid" &&
             std::find(data.begin(), data.end(), '\0') == data.end()) {
    mesh = read_stl_ascii(path, data);
  } else if (data.size() >= 84) {
    return make_error(path, ": binary STL header says ", n, " triangles (", 84 + 50 * static_cast<std::uint64_t>(n),
                      " bytes) but the file has ", data.size(), " bytes, and it does not start with 'solid'");
  } else {
    return make_error(path, ": ", data.size(), " bytes: too short for a binary STL (84-byte header) and not ASCII");
  }
  if (!mesh) return mesh;
  if (mesh->triangles.empty()) return make_error(path, ": no triangles");
  mesh->compute_normals();
  return mesh;
}

Result<Mesh> read_obj(const std::string& path) {
  if (Status s = check_readable(path); !s) return s.error();
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  config.mtl_search_path = "";
  // tinyobjloader (2.0.0rc10) has undefined behaviour on two kinds of input, both found by
  // fuzz/anatomy_fuzz and defused in the text before parsing: the joint of a `vw` (vertex
  // weight) record is cast to int unchecked (`vw 0 1e30 1`; weights are not read here, so those
  // records become comments), and an exponent beyond int overflows (defuse_exponents). Parsing
  // from memory also keeps `mtllib` from opening other files (materials are not read either).
  std::string text;
  {
    std::ifstream in(path, std::ios::binary);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  blank_vertex_weights(text);
  defuse_exponents(text);
  tinyobj::ObjReader reader;
  try {
    if (!reader.ParseFromString(text, "", config)) {
      std::string err = reader.Error();
      while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
      return make_error(path, ": ", err.empty() ? std::string("cannot parse OBJ") : err);
    }
  } catch (const std::exception& e) {
    return make_error(path, ": OBJ parser failed: ", e.what());
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  Mesh mesh;
  const std::size_t nv = attrib.vertices.size() / 3;
  mesh.positions.resize(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    mesh.positions[i] = Eigen::Vector3f(attrib.vertices[3 * i], attrib.vertices[3 * i + 1], attrib.vertices[3 * i + 2]);
    if (!mesh.positions[i].allFinite()) return make_error(path, ": vertex ", i + 1, " is not finite");
  }
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const auto& idx = shape.mesh.indices;
    std::size_t offset = 0;
    for (std::size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f) {
      const unsigned fv = shape.mesh.num_face_vertices[f];
      if (offset + fv > idx.size()) return make_error(path, ": shape '", shape.name, "': face ", f + 1, " truncated");
      if (fv == 3) {
        std::array<std::uint32_t, 3> t{};
        for (unsigned k = 0; k < 3; ++k) {
          const int v = idx[offset + k].vertex_index;
          if (v < 0 || static_cast<std::size_t>(v) >= nv) {
            return make_error(path, ": shape '", shape.name, "': face ", f + 1, " refers to vertex ", v + 1, " of ", nv);
          }
          t[k] = static_cast<std::uint32_t>(v);
        }
        if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) mesh.triangles.push_back(t);
      }
      offset += fv;
    }
  }
  if (mesh.triangles.empty()) {
    return make_error(path, ": no triangles (", nv, " vertices; an OBJ needs 'f' records)");
  }
  // Drop vertices no face uses (loose edges of decimated exports) so bounds and PCA see the surface.
  std::vector<std::int64_t> remap(nv, -1);
  Mesh used;
  for (auto& t : mesh.triangles) {
    for (auto& v : t) {
      if (remap[v] < 0) {
        remap[v] = static_cast<std::int64_t>(used.positions.size());
        used.positions.push_back(mesh.positions[v]);
      }
      v = static_cast<std::uint32_t>(remap[v]);
    }
  }
  used.triangles = std::move(mesh.triangles);
  used.compute_normals();
  return used;
}

Result<std::vector<NamedMesh>> read_gltf_meshes(const std::string& path) {
  if (Status s = check_readable(path); !s) return s.error();
  tinygltf::Model model;
  if (Status s = detail::load_gltf(path, &model); !s) return s.error();
  std::vector<NamedMesh> out;
  const int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
  std::vector<int> roots;
  if (scene < static_cast<int>(model.scenes.size())) {
    roots = model.scenes[scene].nodes;
  } else {
    for (std::size_t i = 0; i < model.nodes.size(); ++i) roots.push_back(static_cast<int>(i));  // no scene
  }
  std::vector<int> visited(model.nodes.size(), 0);
  Status failure;
  // Depth first, children in file order, with an explicit stack: recursion overflowed the stack
  // on a chain of a few thousand nodes (a 64 KB file; reproduced through fuzz/anatomy_fuzz).
  std::vector<std::pair<int, Eigen::Affine3d>> pending;
  for (auto r = roots.rbegin(); r != roots.rend(); ++r) pending.emplace_back(*r, Eigen::Affine3d::Identity());
  auto visit = [&](int n, const Eigen::Affine3d& X_parent) {
    if (!failure || n < 0 || n >= static_cast<int>(model.nodes.size()) || visited[n]) return;
    visited[n] = 1;
    const tinygltf::Node& node = model.nodes[n];
    Eigen::Affine3d X_local = Eigen::Affine3d::Identity();
    if (node.matrix.size() == 16) {
      Eigen::Matrix4d M;
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) M(r, c) = node.matrix[4 * c + r];
      X_local.matrix() = M;
    } else {
      if (node.translation.size() == 3) X_local.translate(Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]));
      if (node.rotation.size() == 4) {
        X_local.rotate(Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]).normalized());
      }
      if (node.scale.size() == 3) X_local.scale(Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]));
    }
    const Eigen::Affine3d X = X_parent * X_local;
    if (node.mesh >= 0) {
      if (node.mesh >= static_cast<int>(model.meshes.size())) {
        failure = make_error(path, ": node ", n, " ('", node.name, "') refers to mesh ", node.mesh, " of ",
                             model.meshes.size());
        return;
      }
      const tinygltf::Mesh& gm = model.meshes[node.mesh];
      NamedMesh piece;
      piece.name = !node.name.empty() ? node.name : !gm.name.empty() ? gm.name : "mesh" + std::to_string(node.mesh);
      for (std::size_t p = 0; p < gm.primitives.size(); ++p) {
        const tinygltf::Primitive& prim = gm.primitives[p];
        if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1) continue;
        auto pos = prim.attributes.find("POSITION");
        if (pos == prim.attributes.end()) {
          failure = make_error(path, ": mesh '", gm.name, "' primitive ", p, " has no POSITION");
          return;
        }
        std::vector<double> xyz;
        if (Status s = detail::read_accessor(model, pos->second, 3, path, &xyz); !s) {
          failure = s;
          return;
        }
        Mesh m;
        for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
          m.positions.push_back((X * Eigen::Vector3d(xyz[i], xyz[i + 1], xyz[i + 2])).cast<float>());
        }
        std::vector<std::uint32_t> idx;
        if (prim.indices >= 0) {
          if (Status s = detail::read_indices(model, prim.indices, path, &idx); !s) {
            failure = s;
            return;
          }
        } else {
          for (std::uint32_t i = 0; i < m.positions.size(); ++i) idx.push_back(i);
        }
        for (std::size_t i = 0; i + 2 < idx.size(); i += 3) {
          for (int k = 0; k < 3; ++k) {
            if (idx[i + k] >= m.positions.size()) {
              failure = make_error(path, ": mesh '", gm.name, "' primitive ", p, ": index ", idx[i + k], " of ",
                                   m.positions.size(), " vertices");
              return;
            }
          }
          m.triangles.push_back({idx[i], idx[i + 1], idx[i + 2]});
        }
        piece.mesh.append(m);
      }
      if (!piece.mesh.triangles.empty()) {
        piece.mesh.compute_normals();
        out.push_back(std::move(piece));
      }
    }
    for (auto c = node.children.rbegin(); c != node.children.rend(); ++c) pending.emplace_back(*c, X);
  };
  while (failure && !pending.empty()) {
    const auto [n, X_parent] = pending.back();
    pending.pop_back();
    visit(n, X_parent);
  }
  if (!failure) return failure.error();
  if (out.empty()) return make_error(path, ": no triangle meshes in the scene");
  return out;
}

Result<std::vector<NamedMesh>> read_mesh_file(const std::string& path) {
  const std::string ext = lower(fs::path(path).extension().string());
  const std::string stem = fs::path(path).stem().string();
  if (ext == ".obj" || ext == ".stl") {
    Result<Mesh> m = ext == ".obj" ? read_obj(path) : read_stl(path);
    if (!m) return m.error();
    return std::vector<NamedMesh>{NamedMesh{stem, std::move(*m)}};
  }
  if (ext == ".gltf" || ext == ".glb") return read_gltf_meshes(path);
  return make_error(path, ": unknown mesh extension '", ext, "' (expected .obj, .stl, .gltf or .glb)");
}

Result<Eigen::Matrix3d> axes_to_A(const std::string& up, const std::string& front) {
  auto axis = [](const std::string& s) -> std::optional<Eigen::Vector3d> {
    std::string a = lower(s);
    double sign = 1;
    if (!a.empty() && (a[0] == '-' || a[0] == '+')) {
      sign = a[0] == '-' ? -1 : 1;
      a = a.substr(1);
    }
    if (a == "x") return Eigen::Vector3d(sign, 0, 0);
    if (a == "y") return Eigen::Vector3d(0, sign, 0);
    if (a == "z") return Eigen::Vector3d(0, 0, sign);
    return std::nullopt;
  };
  auto u = axis(up), f = axis(front);
  if (!u) return make_error("up axis '", up, "': expected one of x, y, z, -x, -y, -z");
  if (!f) return make_error("front axis '", front, "': expected one of x, y, z, -x, -y, -z");
  if (std::abs(u->dot(*f)) > 0.5) return make_error("up '", up, "' and front '", front, "' must be perpendicular");
  // Rows of R_AF: A's axes in file coordinates. A.y = up, A.z = back = −front, A.x = y × z.
  Eigen::Matrix3d R;
  R.row(1) = u->transpose();
  R.row(2) = -f->transpose();
  R.row(0) = u->cross(-*f).transpose();
  return R;
}

void transform_mesh(Mesh& mesh, const Eigen::Affine3d& X) {
  const Eigen::Affine3f Xf = X.cast<float>();
  for (auto& p : mesh.positions) p = Xf * p;
  const Eigen::Matrix3f N = Xf.linear().inverse().transpose();
  for (auto& n : mesh.normals) {
    n = N * n;
    const float len = n.norm();
    if (len > 0) n /= len;
  }
  if (X.linear().determinant() < 0) {
    for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
  }
}

}  // namespace anatomirror::anatomy
