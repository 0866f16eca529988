#include "anatomirror/anatomy/import.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string_view>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <nlohmann/json.hpp>

#include "anatomirror/anatomy/mesh_io.hpp"
#include "anatomirror/anatomy/rig.hpp"
#include "anatomirror/io/json_limits.hpp"

namespace anatomirror::anatomy {
namespace {

namespace fs = std::filesystem;
using core::JointId;
using Eigen::Vector3d;
using json = nlohmann::json;

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool has(const std::string& s, std::string_view word) { return s.find(word) != std::string::npos; }

// Whole-word search ("right" in "acromial part of right deltoid", not in "bright").
bool has_word(const std::string& s, std::string_view word) {
  for (std::size_t p = s.find(word); p != std::string::npos; p = s.find(word, p + 1)) {
    const bool start = p == 0 || !std::isalpha(static_cast<unsigned char>(s[p - 1]));
    const std::size_t e = p + word.size();
    const bool end = e == s.size() || !std::isalpha(static_cast<unsigned char>(s[e]));
    if (start && end) return true;
  }
  return false;
}

JointId sided(Side side, JointId left, JointId right) { return side == Side::Left ? left : right; }

Vector3d centroid(const Mesh& m) {
  Vector3d c = Vector3d::Zero();
  for (const auto& p : m.positions) c += p.cast<double>();
  return m.positions.empty() ? c : Vector3d(c / static_cast<double>(m.positions.size()));
}

double point_segment_distance(const Vector3d& p, const Vector3d& a, const Vector3d& b) {
  const Vector3d ab = b - a;
  const double t = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

/// The segment whose bone (joint → child) passes nearest `p`, among segments that carry one.
JointId nearest_segment(const core::JointPositions& joints_A, const Vector3d& p, Side side) {
  double best = 1e300;
  JointId out = JointId::SpineBase;
  for (const core::Bone& bone : core::bones()) {
    const Region r = region_of(bone.parent);
    // Keep a sided part on its own side (the pelvis and thorax children are mid-line).
    if (side == Side::Left && (r == Region::RightArm || r == Region::RightLeg)) continue;
    if (side == Side::Right && (r == Region::LeftArm || r == Region::LeftLeg)) continue;
    const double d = point_segment_distance(p, joints_A[core::index(bone.parent)], joints_A[core::index(bone.child)]);
    if (d < best) {
      best = d;
      out = bone.parent;
    }
  }
  return out;
}

}  // namespace

bool glob_match(std::string_view pattern, std::string_view text) {
  // Iterative wildcard match with backtracking to the last '*'.
  std::size_t p = 0, t = 0, star = std::string_view::npos, mark = 0;
  auto eq = [](char a, char b) {
    return std::tolower(static_cast<unsigned char>(a)) == std::tolower(static_cast<unsigned char>(b));
  };
  while (t < text.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || (pattern[p] != '*' && eq(pattern[p], text[t])))) {
      ++p;
      ++t;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      mark = t;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      t = ++mark;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

StructureClass classify_structure(std::string_view name_in) {
  const std::string n = lower(name_in);
  StructureClass c;
  if (has_word(n, "right")) c.side = Side::Right;
  if (has_word(n, "left")) c.side = Side::Left;
  const Side s = c.side;
  auto set = [&c](System sys, std::optional<JointId> seg) {
    c.system = sys;
    c.segment = seg;
  };
  auto any = [&n](std::initializer_list<std::string_view> words) {
    for (auto w : words)
      if (has(n, w)) return true;
    return false;
  };
  // Skin first: "skin" never names a bone or muscle.
  if (has_word(n, "skin") || has(n, "integument")) {
    set(System::Skin, std::nullopt);
    return c;
  }
  // Bones.
  if (has(n, "femur")) set(System::Bone, sided(s, JointId::HipLeft, JointId::HipRight));
  else if (any({"patella", "tibia", "fibula"}) && !has(n, "tibialis") && !has(n, "fibularis")) set(System::Bone, sided(s, JointId::KneeLeft, JointId::KneeRight));
  else if (has(n, "humerus")) set(System::Bone, sided(s, JointId::ShoulderLeft, JointId::ShoulderRight));
  else if ((has_word(n, "radius") || has_word(n, "ulna"))) set(System::Bone, sided(s, JointId::ElbowLeft, JointId::ElbowRight));
  else if (any({"scaphoid", "lunate", "triquetral", "pisiform", "trapezium", "trapezoid", "capitate", "hamate", "metacarpal", "carpal"}))
    set(System::Bone, sided(s, JointId::WristLeft, JointId::WristRight));
  else if (has(n, "phalan") && any({"finger", "thumb", "hand"})) set(System::Bone, sided(s, JointId::HandLeft, JointId::HandRight));
  else if (any({"calcaneus", "talus", "navicular", "cuboid", "cuneiform", "metatarsal", "tarsal"}) ||
           (any({"phalan", "sesamoid"}) && any({"toe", "foot"})))
    set(System::Bone, sided(s, JointId::AnkleLeft, JointId::AnkleRight));
  else if (has(n, "cervical vertebra") || n == "atlas" || n == "axis") set(System::Bone, JointId::Neck);
  else if (has(n, "thoracic vertebra")) set(System::Bone, JointId::SpineMid);
  else if (any({"lumbar vertebra", "sacrum", "coccyx", "hip bone", "pelvis", "ilium", "ischium", "pubis"}))
    set(System::Bone, JointId::SpineBase);
  else if (any({"rib", "costal cartilage", "sternum", "manubrium", "xiphoid"}) && !has(n, "fibula")) set(System::Bone, JointId::SpineMid);
  else if (any({"clavicle", "scapula"})) set(System::Bone, JointId::SpineShoulder);
  else if (any({"skull", "cranium", "frontal bone", "occipital bone", "sphenoid", "ethmoid", "vomer", "parietal bone",
                "temporal bone", "maxilla", "zygomatic", "nasal bone", "lacrimal", "palatine", "nasal concha", "mandible",
                "hyoid"}))
    set(System::Bone, JointId::Neck);
  else if (has_word(n, "vertebra") || has_word(n, "bone")) set(System::Bone, std::nullopt);
  // Muscles (the specific names before the general ones).
  else if (any({"biceps femoris", "rectus femoris", "vastus", "adductor", "sartorius", "semitendinosus", "semimembranosus",
                "gracilis", "tensor fasciae", "pectineus", "hamstring", "quadriceps"}))
    set(System::Muscle, sided(s, JointId::HipLeft, JointId::HipRight));
  else if (any({"gastrocnemius", "soleus", "tibialis", "fibularis", "peroneus", "extensor digitorum longus", "popliteus"}))
    set(System::Muscle, sided(s, JointId::KneeLeft, JointId::KneeRight));
  else if (any({"deltoid", "biceps brachii", "triceps", "brachialis", "coracobrachialis"}))
    set(System::Muscle, sided(s, JointId::ShoulderLeft, JointId::ShoulderRight));
  else if (any({"brachioradialis", "carpi", "pronator", "supinator", "flexor digitorum", "extensor digitorum"}))
    set(System::Muscle, sided(s, JointId::ElbowLeft, JointId::ElbowRight));
  else if (any({"pectoralis", "trapezius", "latissimus", "rhomboid", "serratus", "infraspinatus", "supraspinatus", "teres",
                "subscapularis"}))
    set(System::Muscle, JointId::SpineShoulder);
  else if (any({"diaphragm", "intercostal"})) set(System::Muscle, JointId::SpineMid);
  else if (any({"oblique", "rectus abdominis", "transversus abdominis", "psoas", "iliacus", "gluteus", "quadratus lumborum"}))
    set(System::Muscle, JointId::SpineBase);
  else if (any({"sternocleidomastoid", "scalene", "masseter", "temporalis", "platysma"})) set(System::Muscle, JointId::Neck);
  else if (has(n, "muscle")) set(System::Muscle, std::nullopt);
  // Organs: the brain rides the head; trunk organs take the nearest segment.
  else if (any({"brain", "cerebr", "cerebell", "gyrus", "lobule", "hippocamp", "thalam", "colliculus", "insula", "internal capsule",
                "pineal", "habenula", "tuber cinereum", "hindbrain", "metencephalon", "aqueduct", "lateral ventricle",
                "third ventricle", "fourth ventricle", "white matter", "pons", "medulla", "eye"}))
    set(System::Organ, JointId::Neck);
  else if (any({"heart", "atrium", "ventricle", "lung", "trachea", "bronch", "esophag", "liver", "hepat", "stomach", "spleen",
                "pancrea", "gallbladder", "kidney", "duoden", "jejun", "ileum", "ileocecal", "intestin", "colon", "rectum",
                "bladder", "caecum", "cecum", "appendix", "prostate", "uterus", "organ"}))
    set(System::Organ, std::nullopt);
  return c;
}


Result<ImportMapping> parse_mapping(const std::string& json_text, const std::string& source) {
  if (Status s = io::check_json_depth(json_text, source); !s) return s.error();
  json doc;
  try {
    doc = json::parse(json_text, nullptr, true, /*ignore_comments=*/true);
  } catch (const json::parse_error& e) {
    return make_error(source, ": byte ", e.byte, ": not valid JSON: ", e.what());
  } catch (const json::exception& e) {
    // parse also throws out_of_range (406) for a number beyond a double, e.g. 1e3000 (found by
    // fuzz/anatomy_fuzz: it escaped and terminated the program).
    return make_error(source, ": not valid JSON: ", e.what());
  }
  if (!doc.is_object()) return make_error(source, ": expected a JSON object at the top level");
  ImportMapping m;
  m.source = source;
  static const std::set<std::string> kTop{"units_to_m", "up", "front", "offset_m", "unmatched", "structures"};
  for (const auto& [key, value] : doc.items()) {
    if (!kTop.count(key)) {
      return make_error(source, ": unknown key '", key, "' (expected units_to_m, up, front, offset_m, unmatched, structures)");
    }
  }
  if (doc.contains("units_to_m")) {
    const json& u = doc["units_to_m"];
    if (!u.is_number() || !(u.get<double>() > 0) || !std::isfinite(u.get<double>())) {
      return make_error(source, ": units_to_m = ", u.dump(), ", expected a positive number (e.g. 0.001 for mm)");
    }
    m.units_to_m = u.get<double>();
  }
  for (const char* key : {"up", "front"}) {
    if (!doc.contains(key)) continue;
    if (!doc[key].is_string()) return make_error(source, ": ", key, " = ", doc[key].dump(), ", expected an axis like \"z\" or \"-y\"");
    (std::string(key) == "up" ? m.up : m.front) = doc[key].get<std::string>();
  }
  if (auto R = axes_to_A(m.up, m.front); !R) return make_error(source, ": ", R.error().message);
  if (doc.contains("offset_m")) {
    const json& o = doc["offset_m"];
    if (!o.is_array() || o.size() != 3 || !o[0].is_number() || !o[1].is_number() || !o[2].is_number()) {
      return make_error(source, ": offset_m = ", o.dump(), ", expected [x, y, z] in metres");
    }
    m.offset_m = Vector3d(o[0].get<double>(), o[1].get<double>(), o[2].get<double>());
  }
  if (doc.contains("unmatched")) {
    const std::string u = doc["unmatched"].is_string() ? doc["unmatched"].get<std::string>() : doc["unmatched"].dump();
    if (u == "keep") m.unmatched = Unmatched::Keep;
    else if (u == "skip") m.unmatched = Unmatched::Skip;
    else if (u == "error") m.unmatched = Unmatched::Error;
    else return make_error(source, ": unmatched = '", u, "', expected keep, skip or error");
  }
  if (doc.contains("structures")) {
    const json& list = doc["structures"];
    if (!list.is_array()) return make_error(source, ": structures: expected an array of entries");
    static const std::set<std::string> kEntry{"match", "name", "system", "side", "region", "segment", "rigid", "fma_id", "skip"};
    for (std::size_t i = 0; i < list.size(); ++i) {
      const json& e = list[i];
      const std::string at = source + ": structures[" + std::to_string(i) + "]";
      if (!e.is_object()) return make_error(at, ": expected an object");
      if (!e.contains("match") || !e["match"].is_string() || e["match"].get<std::string>().empty()) {
        return make_error(at, ": needs \"match\": a piece name, file stem or glob");
      }
      StructureRule r;
      r.match = e["match"].get<std::string>();
      const std::string where = at + " (match '" + r.match + "')";
      for (const auto& [key, value] : e.items()) {
        if (!kEntry.count(key)) {
          return make_error(where, ": unknown key '", key, "' (expected match, name, system, side, region, segment, rigid, fma_id, skip)");
        }
        if ((key == "rigid" || key == "skip") && !value.is_boolean()) {
          return make_error(where, ": ", key, " = ", value.dump(), ", expected true or false");
        }
        if (key != "rigid" && key != "skip" && !value.is_string()) {
          return make_error(where, ": ", key, " = ", value.dump(), ", expected a string");
        }
      }
      auto str = [&e](const char* key) { return e.contains(key) ? e[key].get<std::string>() : std::string(); };
      r.name = str("name");
      r.fma_id = str("fma_id");
      if (e.contains("system")) {
        r.system = parse_system(str("system"));
        if (!r.system) return make_error(where, ": unknown system '", str("system"), "' (expected skin, bone, muscle or organ)");
      }
      if (e.contains("side")) {
        r.side = parse_side(str("side"));
        if (!r.side) return make_error(where, ": unknown side '", str("side"), "' (expected none, left or right)");
      }
      if (e.contains("region")) {
        r.region = parse_region(str("region"));
        if (!r.region) {
          return make_error(where, ": unknown region '", str("region"),
                            "' (expected head_torso, left_arm, right_arm, left_leg or right_leg)");
        }
      }
      if (e.contains("segment")) {
        r.segment = core::joint_from_name(str("segment"));
        if (!r.segment) {
          return make_error(where, ": unknown segment '", str("segment"),
                            "' (expected a Kinect joint name such as HipRight or SpineMid)");
        }
      }
      if (e.contains("rigid")) r.rigid = e["rigid"].get<bool>();
      if (e.contains("skip")) r.skip = e["skip"].get<bool>();
      m.structures.push_back(std::move(r));
    }
  }
  return m;
}

Result<ImportMapping> read_mapping(const std::string& path) {
  std::ifstream in(path);
  if (!in) return make_error(path, ": cannot open mapping file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_mapping(ss.str(), path);
}

namespace {

/// Adds `mesh` to the structure called `s.name` in `model`, or appends `s`.
void add_or_merge(AnatomyModel& model, Structure s) {
  const int i = model.find(s.name);
  if (i < 0) {
    model.structures.push_back(std::move(s));
    return;
  }
  Structure& t = model.structures[i];
  t.mesh.append(s.mesh);
  if (t.fma_id.empty()) t.fma_id = s.fma_id;
}

void take_skeleton(AnatomyModel& model, const AnatomyModel& reference) {
  model.sex = reference.sex;
  model.stature_m = reference.stature_m;
  model.skeleton = reference.skeleton;
  model.bind_pose = reference.bind_pose;
  model.joints_A = reference.joints_A;
}

}  // namespace

Result<AnatomyModel> import_meshes(const std::vector<std::string>& inputs, const ImportMapping& mapping,
                                   const AnatomyModel& reference) {
  if (inputs.empty()) return make_error("import: no mesh files given");
  if (Status s = reference.skeleton.validate(); !s) return make_error("import: reference skeleton: ", s.error().message);
  auto R = axes_to_A(mapping.up, mapping.front);
  if (!R) return make_error(mapping.source, ": ", R.error().message);
  Eigen::Affine3d X = Eigen::Affine3d::Identity();
  X.linear() = *R * mapping.units_to_m;
  X.translation() = mapping.offset_m;

  struct Piece {
    std::string file;
    NamedMesh mesh;
  };
  std::vector<Piece> pieces;
  for (const std::string& in : inputs) {
    std::vector<std::string> files;
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      for (const auto& e : fs::directory_iterator(in, ec)) {
        const std::string ext = lower(e.path().extension().string());
        if (e.is_regular_file() && (ext == ".obj" || ext == ".stl" || ext == ".gltf" || ext == ".glb")) {
          files.push_back(e.path().string());
        }
      }
      std::sort(files.begin(), files.end());
      if (files.empty()) return make_error(in, ": no .obj, .stl, .gltf or .glb files in this folder");
    } else {
      files.push_back(in);
    }
    for (const std::string& f : files) {
      auto read = read_mesh_file(f);
      if (!read) return read.error();
      for (NamedMesh& nm : *read) pieces.push_back({f, std::move(nm)});
    }
  }

  AnatomyModel model;
  take_skeleton(model, reference);
  model.source = inputs.size() == 1 ? inputs[0] : inputs[0] + " (+" + std::to_string(inputs.size() - 1) + ")";
  std::vector<int> matches(mapping.structures.size(), 0);
  for (Piece& piece : pieces) {
    const std::string stem = fs::path(piece.file).stem().string();
    const std::string filename = fs::path(piece.file).filename().string();
    const StructureRule* rule = nullptr;
    for (std::size_t r = 0; r < mapping.structures.size(); ++r) {
      const std::string& pat = mapping.structures[r].match;
      if (glob_match(pat, piece.mesh.name) || glob_match(pat, stem) || glob_match(pat, filename)) {
        rule = &mapping.structures[r];
        ++matches[r];
        break;
      }
    }
    if (!rule && mapping.unmatched == Unmatched::Skip) continue;
    if (!rule && mapping.unmatched == Unmatched::Error) {
      return make_error(mapping.source, ": no structures entry matches piece '", piece.mesh.name, "' of ", piece.file);
    }
    if (rule && rule->skip) continue;
    Structure s;
    s.name = rule && !rule->name.empty() ? rule->name : piece.mesh.name;
    const StructureClass c = classify_structure(s.name);
    const std::optional<System> system = rule && rule->system ? rule->system : c.system;
    if (!system) {
      return make_error(mapping.source, ": piece '", piece.mesh.name, "' of ", piece.file,
                        ": its name does not say its system; add {\"match\": \"", piece.mesh.name,
                        "\", \"system\": \"bone|muscle|organ|skin\"}");
    }
    s.system = *system;
    s.side = rule && rule->side ? *rule->side : c.side;
    s.fma_id = rule ? rule->fma_id : std::string();
    s.mesh = std::move(piece.mesh.mesh);
    transform_mesh(s.mesh, X);
    if (rule && rule->segment) s.segment = *rule->segment;
    else if (c.segment) s.segment = *c.segment;
    else s.segment = nearest_segment(model.joints_A, centroid(s.mesh), s.side);
    s.region = rule && rule->region ? *rule->region : region_of(s.segment);
    s.rigid = rule && rule->rigid ? *rule->rigid : s.system == System::Bone;
    add_or_merge(model, std::move(s));
  }
  for (std::size_t r = 0; r < matches.size(); ++r) {
    if (matches[r] == 0) {
      return make_error(mapping.source, ": structures[", r, "] (match '", mapping.structures[r].match,
                        "') matches no mesh file or piece");
    }
  }
  if (model.structures.empty()) return make_error(mapping.source, ": every piece was skipped; nothing to import");
  if (Status s = rig_model(model); !s) return make_error("import: rigging failed: ", s.error().message);
  return model;
}

// ---------------------------------------------------------------------------------------------
// BodyParts3D

namespace {

constexpr double kBp3dUnitToMm = 213.01;  // ../shared/data/bodyparts3d/README.md "Units and frame"

struct Bp3dPart {
  std::string fma_id, name, system, side, file;
};

Result<std::vector<Bp3dPart>> read_parts_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return make_error(path, ": cannot open (is this a BodyParts3D folder with parts.csv?)");
  std::string line;
  std::vector<Bp3dPart> parts;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    if (line_no == 1) {
      if (line != "fma_id,name,system,side,file") {
        return make_error(path, ":1: header '", line, "', expected 'fma_id,name,system,side,file'");
      }
      continue;
    }
    if (f.size() != 5) return make_error(path, ":", line_no, ": ", f.size(), " fields, expected 5");
    parts.push_back({f[0], f[1], f[2], f[3], f[4]});
  }
  if (parts.empty()) return make_error(path, ": no parts");
  return parts;
}

/// Algebraic least-squares sphere: |p|² = 2 c·p + (r² − |c|²).
bool fit_sphere(const std::vector<Vector3d>& pts, Vector3d* centre, double* radius) {
  if (pts.size() < 8) return false;
  Eigen::MatrixXd A(pts.size(), 4);
  Eigen::VectorXd b(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    A.row(i) << 2 * pts[i].x(), 2 * pts[i].y(), 2 * pts[i].z(), 1.0;
    b[i] = pts[i].squaredNorm();
  }
  const Eigen::Vector4d x = A.colPivHouseholderQr().solve(b);
  *centre = x.head<3>();
  const double r2 = x[3] + centre->squaredNorm();
  if (!(r2 > 0)) return false;
  *radius = std::sqrt(r2);
  return true;
}

std::vector<Vector3d> vertices(const Mesh& m) {
  std::vector<Vector3d> v;
  v.reserve(m.positions.size());
  for (const auto& p : m.positions) v.push_back(p.cast<double>());
  return v;
}

/// The centre of a long bone's proximal head (femur, humerus): a sphere through the vertices of
/// the cap near the highest point, refined once on the vertices close to that sphere.
std::optional<Vector3d> head_centre(const Mesh& bone, double cap_m) {
  const auto v = vertices(bone);
  if (v.empty()) return std::nullopt;
  const Vector3d top = *std::max_element(v.begin(), v.end(), [](const Vector3d& a, const Vector3d& b) { return a.y() < b.y(); });
  std::vector<Vector3d> cap;
  for (const auto& p : v)
    if ((p - top).norm() < cap_m) cap.push_back(p);
  Vector3d c;
  double r;
  if (!fit_sphere(cap, &c, &r)) return std::nullopt;
  std::vector<Vector3d> near;
  for (const auto& p : v)
    if (std::abs((p - c).norm() - r) < 0.004 && p.y() > c.y() - 0.5 * r) near.push_back(p);
  Vector3d c2;
  double r2;
  if (fit_sphere(near, &c2, &r2) && (c2 - c).norm() < r) return c2;
  return c;
}

double min_y(const Mesh& m) {
  double y = 1e300;
  for (const auto& p : m.positions) y = std::min<double>(y, p.y());
  return y;
}
double max_y(const Mesh& m) {
  double y = -1e300;
  for (const auto& p : m.positions) y = std::max<double>(y, p.y());
  return y;
}
Vector3d lowest(const Mesh& m) {
  Vector3d best(0, 1e300, 0);
  for (const auto& p : m.positions)
    if (p.y() < best.y()) best = p.cast<double>();
  return best;
}
/// Centroid of the vertices within `slab_m` of the lowest point.
Vector3d distal_centroid(const Mesh& m, double slab_m) {
  const double y0 = min_y(m);
  Vector3d c = Vector3d::Zero();
  int n = 0;
  for (const auto& p : m.positions) {
    if (p.y() < y0 + slab_m) {
      c += p.cast<double>();
      ++n;
    }
  }
  return n ? Vector3d(c / n) : c;
}

/// Limb joint centres from the bones of `model` (BodyParts3D names), A axes.
void estimate_joints(const AnatomyModel& model, core::JointPositions* p, std::array<bool, core::kJointCount>* ok) {
  ok->fill(false);
  auto bone = [&model](const std::string& n) -> const Mesh* {
    const int i = model.find(n);
    return i < 0 || model.structures[i].mesh.positions.empty() ? nullptr : &model.structures[i].mesh;
  };
  auto set = [&](JointId j, const std::optional<Vector3d>& v) {
    if (v) {
      (*p)[core::index(j)] = *v;
      (*ok)[core::index(j)] = true;
    }
  };
  for (const bool left : {false, true}) {
    const std::string side = left ? "left " : "right ";
    auto J = [left](JointId l, JointId r) { return left ? l : r; };
    const Mesh* femur = bone(side + "femur");
    const Mesh* tibia = bone(side + "tibia");
    const Mesh* fibula = bone(side + "fibula");
    const Mesh* humerus = bone(side + "humerus");
    const Mesh* radius = bone(side + "radius");
    const Mesh* ulna = bone(side + "ulna");
    if (femur) set(J(JointId::HipLeft, JointId::HipRight), head_centre(*femur, 0.030));
    if (femur && tibia) {
      Vector3d k = distal_centroid(*femur, 0.025);
      k.y() = 0.5 * (min_y(*femur) + max_y(*tibia));
      set(J(JointId::KneeLeft, JointId::KneeRight), k);
    }
    if (tibia && fibula) set(J(JointId::AnkleLeft, JointId::AnkleRight), Vector3d(0.5 * (lowest(*tibia) + lowest(*fibula))));
    if (humerus) set(J(JointId::ShoulderLeft, JointId::ShoulderRight), head_centre(*humerus, 0.028));
    if (humerus) set(J(JointId::ElbowLeft, JointId::ElbowRight), distal_centroid(*humerus, 0.02));
    if (radius && ulna) set(J(JointId::WristLeft, JointId::WristRight), Vector3d(0.5 * (lowest(*radius) + lowest(*ulna))));
  }
}

// Structures BodyParts3D 4.0 lacks (README "Not included"), taken from the generated model.
bool lacking_in_bp3d(const Structure& s) {
  if (s.system == System::Skin) return true;
  const std::string n = lower(s.name);
  for (const char* w : {"lung", "rectus abdominis", "latissimus dorsi", "coccyx"})
    if (has(n, w)) return true;
  return false;
}

}  // namespace

Result<AnatomyModel> import_bodyparts3d(const std::string& dir, const AnatomyModel& generated,
                                        const Bp3dImportOptions& options, Bp3dImportReport* report) {
  Bp3dImportReport rep;
  if (Status s = generated.skeleton.validate(); !s) return make_error("bodyparts3d: generated skeleton: ", s.error().message);
  auto parts = read_parts_csv((fs::path(dir) / "parts.csv").string());
  if (!parts) return parts.error();
  auto R = axes_to_A("z", "-y");  // LPS: +z superior, the face toward −y
  Eigen::Affine3d X = Eigen::Affine3d::Identity();
  X.linear() = *R * (kBp3dUnitToMm / 1000.0);

  AnatomyModel model;
  take_skeleton(model, generated);
  model.source = "bodyparts3d";
  for (const Bp3dPart& part : *parts) {
    const std::string file = (fs::path(dir) / part.file).string();
    auto mesh = read_obj(file);
    if (!mesh) return mesh.error();
    ++rep.parts_read;
    Structure s;
    s.name = part.name;
    s.fma_id = part.fma_id;
    auto system = parse_system(part.system);
    if (!system) return make_error(dir, "/parts.csv: part ", part.file, ": unknown system '", part.system, "'");
    s.system = *system;
    s.side = part.side == "R" ? Side::Right : part.side == "L" ? Side::Left : Side::None;
    s.mesh = std::move(*mesh);
    transform_mesh(s.mesh, X);
    s.rigid = s.system == System::Bone;
    add_or_merge(model, std::move(s));
  }
  rep.structures = static_cast<int>(model.structures.size());
  {
    Eigen::AlignedBox3f box;
    for (const auto& s : model.structures) box.extend(s.mesh.bounds());
    rep.stature_m = box.sizes().y();
  }

  core::JointPositions est{};
  std::array<bool, core::kJointCount> ok{};
  estimate_joints(model, &est, &ok);
  if (options.align) {
    for (JointId j : {JointId::HipLeft, JointId::HipRight, JointId::KneeLeft, JointId::KneeRight, JointId::AnkleLeft,
                      JointId::AnkleRight, JointId::ShoulderLeft, JointId::ShoulderRight}) {
      if (ok[core::index(j)]) rep.fit_joints.push_back(j);
    }
    if (rep.fit_joints.size() < 4) {
      return make_error(dir, ": found ", rep.fit_joints.size(),
                        " of the 8 hip, knee, ankle and shoulder centres (need the femurs, tibiae, fibulae, humeri)");
    }
    Eigen::Matrix3Xd src(3, rep.fit_joints.size()), dst(3, rep.fit_joints.size());
    for (std::size_t i = 0; i < rep.fit_joints.size(); ++i) {
      src.col(i) = est[core::index(rep.fit_joints[i])];
      dst.col(i) = generated.joints_A[core::index(rep.fit_joints[i])];
    }
    const Eigen::Matrix4d T = Eigen::umeyama(src, dst, true);
    rep.scale = std::cbrt(T.topLeftCorner<3, 3>().determinant());
    rep.R = T.topLeftCorner<3, 3>() / rep.scale;
    rep.t = T.topRightCorner<3, 1>();
    Eigen::Affine3d F = Eigen::Affine3d::Identity();
    F.matrix() = T;
    for (Structure& s : model.structures) transform_mesh(s.mesh, F);
    for (int j = 0; j < core::kJointCount; ++j)
      if (ok[j]) est[j] = F * est[j];
    double ss = 0;
    for (std::size_t i = 0; i < rep.fit_joints.size(); ++i) {
      ss += (est[core::index(rep.fit_joints[i])] - dst.col(i)).squaredNorm();
    }
    rep.fit_rms_m = std::sqrt(ss / rep.fit_joints.size());
  }
  // Segments against BodyParts3D's own arms: its subject stands in the anatomical position,
  // arms hanging, where the generated bind pose has them abducted (25°), so an arm muscle is
  // nearest the arm's own bones, not the generated skeleton's.
  core::JointPositions bp_joints = model.joints_A;
  const auto has_arm = [&ok](bool left) {
    for (JointId j : {JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft}) {
      if (!ok[core::index(left ? j : core::mirror(j))]) return false;
    }
    return true;
  };
  for (const bool left : {true, false}) {
    if (!options.align || !has_arm(left)) continue;
    const auto J = [left](JointId l) { return left ? l : core::mirror(l); };
    for (JointId j : {JointId::ShoulderLeft, JointId::ElbowLeft, JointId::WristLeft}) bp_joints[core::index(J(j))] = est[core::index(J(j))];
    // The hand's joints go on past the wrist along the forearm, as far as the generated ones.
    const Vector3d w = est[core::index(J(JointId::WristLeft))];
    const Vector3d dir = (w - est[core::index(J(JointId::ElbowLeft))]).normalized();
    const Vector3d gw = model.joints_A[core::index(J(JointId::WristLeft))];
    for (JointId j : {JointId::HandLeft, JointId::HandTipLeft, JointId::ThumbLeft}) {
      bp_joints[core::index(J(j))] = w + dir * (model.joints_A[core::index(J(j))] - gw).norm();
    }
  }
  for (Structure& s : model.structures) {
    const StructureClass c = classify_structure(s.name);
    s.segment = c.segment ? *c.segment : nearest_segment(bp_joints, centroid(s.mesh), s.side);
    s.region = region_of(s.segment);
  }
  // Each arm then turned into the generated bind pose: the whole arm about its shoulder so the
  // upper arm lies along the generated one, then the forearm and hand about the elbow (the
  // skeleton they are rigged to is the generated one: left hanging, their bones would sit a
  // hand's breadth off their joints).
  for (const bool left : {true, false}) {
    if (!options.align || !has_arm(left)) continue;
    const auto J = [left](JointId l) { return left ? l : core::mirror(l); };
    const Vector3d S = est[core::index(J(JointId::ShoulderLeft))];
    const Vector3d E = est[core::index(J(JointId::ElbowLeft))];
    const Vector3d W = est[core::index(J(JointId::WristLeft))];
    const auto& g = model.joints_A;
    const Eigen::Matrix3d R1 =
        Eigen::Quaterniond::FromTwoVectors(E - S, g[core::index(J(JointId::ElbowLeft))] - g[core::index(J(JointId::ShoulderLeft))])
            .toRotationMatrix();
    const Vector3d E1 = S + R1 * (E - S), W1 = S + R1 * (W - S);
    const Eigen::Matrix3d R2 =
        Eigen::Quaterniond::FromTwoVectors(W1 - E1, g[core::index(J(JointId::WristLeft))] - g[core::index(J(JointId::ElbowLeft))])
            .toRotationMatrix();
    // The whole arm about the shoulder; the forearm and hand then about the turned elbow.
    const Eigen::Affine3d arm = Eigen::Translation3d(S) * Eigen::Affine3d(R1) * Eigen::Translation3d(-S);
    const Eigen::Affine3d forearm = Eigen::Translation3d(E1) * Eigen::Affine3d(R2) * Eigen::Translation3d(-E1) * arm;
    const auto is_forearm = [&J](JointId seg) {
      for (JointId j : {JointId::ElbowLeft, JointId::WristLeft, JointId::HandLeft, JointId::HandTipLeft, JointId::ThumbLeft}) {
        if (seg == J(j)) return true;
      }
      return false;
    };
    for (Structure& st : model.structures) {
      if (st.system == System::Skin) continue;
      if (is_forearm(st.segment)) transform_mesh(st.mesh, forearm);
      else if (st.segment == J(JointId::ShoulderLeft)) transform_mesh(st.mesh, arm);
    }
    est[core::index(J(JointId::ElbowLeft))] = E1;
    est[core::index(J(JointId::WristLeft))] = forearm * W;
    rep.arms_reposed.push_back(J(JointId::ShoulderLeft));
  }
  rep.joint_centres_A = est;
  rep.estimated = ok;
  if (options.fill_missing) {
    for (const Structure& g : generated.structures) {
      if (lacking_in_bp3d(g) && model.find(g.name) < 0) {
        model.structures.push_back(g);
        rep.filled.push_back(g.name);
      }
    }
  }
  if (options.rig) {
    if (Status s = rig_model(model); !s) return make_error("bodyparts3d: rigging failed: ", s.error().message);
  }
  if (report) *report = std::move(rep);
  return model;
}

}  // namespace anatomirror::anatomy
