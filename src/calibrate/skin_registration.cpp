// Skin registration to the T-pose frame (calibrate/skin_registration.hpp).
#include "anatomirror/calibrate/skin_registration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include <Eigen/Dense>
#include <nanoflann.hpp>

#include "anatomirror/track/joint_limits.hpp"
#include "anatomirror/track/pose.hpp"

namespace anatomirror::calibrate {

using core::JointId;
using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {

constexpr int kFrames = core::kJointCount;
constexpr int kGlobal = 6;                  // the body's rigid placement: δt, δr
constexpr int kFrameDofs = 9;               // δt, δr, δσ
constexpr int kParams = kGlobal + kFrames * kFrameDofs;
constexpr int kBlend = 4;                   // control frames per vertex

Matrix3d skew(const Vector3d& v) {
  Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

Matrix3d exp_so3(const Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-12) return Matrix3d::Identity() + skew(w);
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

/// The segment a joint's frame spans to: the child along the limb or the spine (none at a leaf).
std::optional<JointId> main_child(JointId j) {
  for (const core::Bone& b : core::bones()) {
    if (b.parent != j) continue;
    switch (b.child) {
      case JointId::HipLeft: case JointId::HipRight: case JointId::ShoulderLeft: case JointId::ShoulderRight:
      case JointId::ThumbLeft: case JointId::ThumbRight:
        continue;
      default:
        return b.child;
    }
  }
  return std::nullopt;
}

/// The clothes' allowance on a vertex riding on `segment` (0: bare skin).
double allowance_of(JointId segment, const SkinRegistrationOptions& o) {
  switch (segment) {
    case JointId::SpineMid: case JointId::SpineShoulder: case JointId::ShoulderLeft: case JointId::ShoulderRight:
      return o.shirt_allowance_m;
    case JointId::SpineBase: case JointId::HipLeft: case JointId::HipRight: case JointId::KneeLeft:
    case JointId::KneeRight:
      return o.trousers_allowance_m;
    default:
      return 0.0;
  }
}

struct CloudAdaptor {
  const std::vector<Vector3d>* p;
  std::size_t kdtree_get_point_count() const { return p->size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const { return (*p)[i][static_cast<int>(d)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }
};
using CloudTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CloudAdaptor>,
                                                      CloudAdaptor, 3, std::size_t>;

/// One skin vertex in the fit: its posed position, its blend of control frames, its way back.
struct Vertex {
  Vector3d xa = Vector3d::Zero();     // at the bind pose, A
  anatomy::VertexWeights skin;        // the model's skinning weights
  Vector3d x = Vector3d::Zero();      // posed (by the Kinect skeleton, then the refined pose), D
  std::array<int, kBlend> frame{};
  std::array<double, kBlend> w{};
  Matrix3d M_inv = Matrix3d::Identity();  // inverse of its skinning blend (D → A), linear part
  Vector3d m = Vector3d::Zero();          // its translation
  JointId segment = JointId::SpineBase;
  anatomy::Region region = anatomy::Region::HeadTorso;
  double allowance = 0.0;
};

/// The control frames' state.
struct State {
  Vector3d t_g = Vector3d::Zero();
  Matrix3d R_g = Matrix3d::Identity();
  Vector3d r_g = Vector3d::Zero();  // R_g as a vector (for its prior)
  std::array<Vector3d, kFrames> t, r, sigma;  // r: the rotation as a vector (for its prior)
  std::array<Matrix3d, kFrames> R;
  State() {
    t.fill(Vector3d::Zero());
    r.fill(Vector3d::Zero());
    sigma.fill(Vector3d::Zero());
    R.fill(Matrix3d::Identity());
  }
};

struct Problem {
  std::vector<Vertex> v;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::array<Vector3d, kFrames> c;   // frames' origins: the user's joints posed, D
  std::array<Matrix3d, kFrames> B;   // frames' scale axes: along the bone, across in the image, in depth
  Vector3d c_g = Vector3d::Zero();   // the body's centre (rotation of the placement)
};

/// A vertex deformed by the frames (x', before the placement).
Vector3d deform(const Problem& P, const State& s, const Vertex& v) {
  Vector3d out = Vector3d::Zero();
  for (int k = 0; k < kBlend; ++k) {
    if (v.w[k] == 0) continue;
    const int j = v.frame[k];
    const Vector3d d = v.x - P.c[j];
    const Vector3d scaled = P.B[j] * (s.sigma[j].array().exp() * (P.B[j].transpose() * d).array()).matrix();
    out += v.w[k] * (P.c[j] + s.t[j] + s.R[j] * scaled);
  }
  return out;
}

Vector3d place(const Problem& P, const State& s, const Vector3d& x) { return P.c_g + s.t_g + s.R_g * (x - P.c_g); }

/// A point on the skin: vertex a, or the point a fraction t along the edge from a to b.
struct SkinPoint {
  int a = 0, b = 0;
  double t = 0.0;
};

/// Adds one residual r = nᵀ·p(θ) − target of the skin point `sp` to the normal equations with
/// weight w: H += w JᵀJ, g += w J r.
void accumulate(const Problem& P, const State& s, const SkinPoint& sp, const Vector3d& n, double r, double w,
                Eigen::MatrixXd& H, Eigen::VectorXd& g) {
  // Sparse row: the global 6 and up to 2 × 4 frames × 9.
  std::array<int, kGlobal + 2 * kBlend * kFrameDofs> idx{};
  std::array<double, kGlobal + 2 * kBlend * kFrameDofs> J{};
  int m = 0;
  auto add = [&](int i, double value) {
    for (int q = 0; q < m; ++q) {
      if (idx[q] == i) {
        J[q] += value;
        return;
      }
    }
    idx[m] = i, J[m++] = value;
  };
  const Vector3d nR = s.R_g.transpose() * n;  // nᵀ R_g
  const std::array<std::pair<int, double>, 2> ends{{{sp.a, 1.0 - sp.t}, {sp.b, sp.t}}};
  for (const auto& [vi, c] : ends) {
    if (c == 0) continue;
    const Vertex& v = P.v[vi];
    const Vector3d xd = deform(P, s, v);
    // ∂p/∂δt_g = I, ∂p/∂δr_g = −[R_g (x' − c_g)]×: the row nᵀ(−[y]×) = (y × n)ᵀ
    const Vector3d jg = (s.R_g * (xd - P.c_g)).cross(n);
    for (int a = 0; a < 3; ++a) add(a, c * n[a]), add(3 + a, c * jg[a]);
    for (int k = 0; k < kBlend; ++k) {
      if (v.w[k] == 0) continue;
      const int j = v.frame[k];
      const int base = kGlobal + j * kFrameDofs;
      const double cw = c * v.w[k];
      const Vector3d local = P.B[j].transpose() * (v.x - P.c[j]);
      const Vector3d es = s.sigma[j].array().exp();
      const Vector3d y = s.R[j] * (P.B[j] * (es.array() * local.array()).matrix());
      // δt_j: w R_g; δr_j: −w R_g [y]×, the row w (y × R_gᵀn)ᵀ; δσ_jk: w R_g R_j b_k e^σk (b_k·d)
      const Vector3d jr = y.cross(nR);
      for (int a = 0; a < 3; ++a) {
        add(base + a, cw * nR[a]);
        add(base + 3 + a, cw * jr[a]);
        add(base + 6 + a, cw * nR.dot(s.R[j] * P.B[j].col(a)) * es[a] * local[a]);
      }
    }
  }
  for (int i = 0; i < m; ++i) {
    g[idx[i]] += w * J[i] * r;
    for (int k = 0; k < m; ++k) H(idx[i], idx[k]) += w * J[i] * J[k];
  }
}

/// The skin's outline for a key point: where the skin's edges cross the key point's slice
/// across the link, the crossing farthest out toward the key point in the image plane.
struct KeyPair {
  SkinPoint at;
  Vector3d n;       // the image-plane direction across the link, toward the key point
  Vector3d target;  // the key point, D
};

Vector3d point_of(const SkinPoint& sp, const std::vector<Vector3d>& x) { return (1 - sp.t) * x[sp.a] + sp.t * x[sp.b]; }

std::vector<KeyPair> key_pairs(const Problem& P, const State& s, const std::vector<KeyPoint>& kps,
                               const std::vector<Vector3d>& placed) {
  std::vector<KeyPair> out;
  for (const KeyPoint& k : kps) {
    if (!k.reliable || !(k.width_m > 0)) continue;
    const auto dash = k.link.find('-');
    if (dash == std::string::npos) continue;
    const auto ja = core::joint_from_name(k.link.substr(0, dash)), jb = core::joint_from_name(k.link.substr(dash + 1));
    if (!ja || !jb) continue;
    const bool torso = *ja == JointId::SpineBase;
    const anatomy::Region region = anatomy::region_of(*ja);
    const Vector3d a = place(P, s, P.c[core::index(*ja)] + s.t[core::index(*ja)]);
    const Vector3d b = place(P, s, P.c[core::index(*jb)] + s.t[core::index(*jb)]);
    const Vector3d d = (b - a).normalized();
    Vector3d across = d.cross(Vector3d::UnitZ());
    if (across.norm() < 0.3) continue;  // the link points at the camera: no outline across it
    across.normalize();
    // A limb's slice: its own region's skin near the link (not the other limb's, nor the
    // trunk's). The trunk's: the trunk's skin and, at the hips, the thighs' tops, which the
    // silhouette cannot tell from it.
    auto on = [&](int i) {
      const anatomy::Region r = P.v[i].region;
      return torso ? r != anatomy::Region::LeftArm && r != anatomy::Region::RightArm : r == region;
    };
    const double reach = torso ? 0.4 : 0.2;
    for (int side = 0; side < 2; ++side) {
      const Vector3d e = side == 0 ? k.p_a_D : k.p_b_D;
      const Vector3d mid = 0.5 * (k.p_a_D + k.p_b_D);
      const Vector3d n = (e - mid).dot(across) >= 0 ? across : Vector3d(-across);
      const double slice = (e - a).dot(d);
      std::optional<SkinPoint> best;
      double best_out = -1e9;
      for (const auto& tri : P.triangles) {
        for (int c = 0; c < 3; ++c) {
          const int i = static_cast<int>(tri[c]), j = static_cast<int>(tri[(c + 1) % 3]);
          if (i > j || !on(i) || !on(j)) continue;  // each edge once (from its lower index)
          const double di = (placed[i] - a).dot(d) - slice, dj = (placed[j] - a).dot(d) - slice;
          if (di * dj > 0 || di == dj) continue;
          const SkinPoint sp{i, j, di / (di - dj)};
          const Vector3d q = point_of(sp, placed) - a;
          if ((q - q.dot(d) * d).norm() > reach) continue;
          if (q.dot(n) > best_out) best_out = q.dot(n), best = sp;
        }
      }
      if (best) out.push_back({*best, n, e});
    }
  }
  return out;
}

}  // namespace

Result<SkinTarget> skin_target(const core::DepthImage16& depth, const core::BodyIndexImage& body_index,
                               std::uint8_t slot, const core::CameraModel& cam, const core::Body& body,
                               const std::vector<KeyPoint>& key_points) {
  if (depth.width != cam.width || depth.height != cam.height || body_index.width != cam.width ||
      body_index.height != cam.height) {
    return make_error("skin registration: the depth (", depth.width, "x", depth.height, ") and body index (",
                      body_index.width, "x", body_index.height, ") images must be ", cam.width, "x", cam.height);
  }
  SkinTarget t;
  t.body = body;
  t.key_points = key_points;
  const int W = cam.width, H = cam.height;
  auto point = [&](int u, int v, Vector3d& p) {
    if (u < 0 || v < 0 || u >= W || v >= H || body_index.at(u, v) != slot) return false;
    const std::uint16_t mm = depth.at(u, v);
    if (mm == 0) return false;
    p = cam.unproject(Eigen::Vector2d(u + 0.5, v + 0.5), mm * 1e-3);
    return true;
  };
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      Vector3d p, l, r, up, dn;
      if (!point(u, v, p)) continue;
      const bool hl = point(u - 1, v, l) && std::abs(l.z() - p.z()) < 0.03;
      const bool hr = point(u + 1, v, r) && std::abs(r.z() - p.z()) < 0.03;
      const bool hu = point(u, v - 1, up) && std::abs(up.z() - p.z()) < 0.03;
      const bool hd = point(u, v + 1, dn) && std::abs(dn.z() - p.z()) < 0.03;
      const Vector3d dx = (hr ? r : p) - (hl ? l : p), dy = (hd ? dn : p) - (hu ? up : p);
      Vector3d n = dx.cross(dy);
      if ((!hl && !hr) || (!hu && !hd) || n.norm() < 1e-12) continue;
      n.normalize();
      if (n.dot(p) > 0) n = -n;
      // Near the silhouette's edge (2 px): the nearest cloud point of any skin point beyond the
      // edge, so the ICP does not pair with these (it would pull the body's sides in).
      bool edge = false;
      for (int dv = -2; dv <= 2 && !edge; ++dv) {
        for (int du = -2; du <= 2 && !edge; ++du) {
          Vector3d q;
          edge = !point(u + du, v + dv, q) || std::abs(q.z() - p.z()) > 0.05;
        }
      }
      t.cloud_D.push_back(p);
      t.normal_D.push_back(n);
      t.edge.push_back(edge ? 1 : 0);
    }
  }
  if (t.cloud_D.size() < 500) {
    return make_error("skin registration: the user has only ", t.cloud_D.size(),
                      " depth pixels with a surface normal in the key frame (at least 500 needed)");
  }
  return t;
}

Result<SkinRegistration> register_skin(const anatomy::AnatomyModel& model, const SkinTarget& target,
                                       const SkinRegistrationOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  if (target.cloud_D.empty() || target.normal_D.size() != target.cloud_D.size()) {
    return make_error("skin registration: the target has no point cloud");
  }
  if (!target.edge.empty() && target.edge.size() != target.cloud_D.size()) {
    return make_error("skin registration: ", target.edge.size(), " edge marks for ", target.cloud_D.size(), " points");
  }
  for (std::size_t i = 0; i < target.cloud_D.size(); ++i) {
    if (!target.cloud_D[i].allFinite() || !target.normal_D[i].allFinite()) {
      return make_error("skin registration: point ", i, " of the cloud is not finite");
    }
  }
  for (const core::Joint& j : target.body.joints) {
    if (!j.p_D.allFinite()) return make_error("skin registration: the key frame's skeleton has a non-finite joint");
  }
  // The model posed by the frame's Kinect skeleton.
  const track::Pose kinect_pose =
      track::solve_pose(core::positions_of(target.body), model.skeleton, track::default_joint_limits());
  Problem P;
  for (std::size_t si = 0; si < model.structures.size(); ++si) {
    const anatomy::Structure& st = model.structures[si];
    if (st.system != anatomy::System::Skin) continue;
    if (st.weights.size() != st.mesh.positions.size()) {
      return make_error("skin registration: the skin \"", st.name, "\" is not rigged");
    }
    const auto first = static_cast<std::uint32_t>(P.v.size());
    for (const auto& tri : st.mesh.triangles) P.triangles.push_back({tri[0] + first, tri[1] + first, tri[2] + first});
    for (std::size_t i = 0; i < st.mesh.positions.size(); ++i) {
      const Vector3d xa = st.mesh.positions[i].cast<double>();
      const anatomy::VertexWeights& vw = st.weights[i];
      Vertex v;
      v.xa = xa;
      v.skin = vw;
      v.region = i < st.vertex_region.size() ? static_cast<anatomy::Region>(st.vertex_region[i]) : st.region;
      std::array<double, kFrames> fw{};
      double best_w = -1;
      for (int k = 0; k < anatomy::kMaxInfluences; ++k) {
        const double w = vw.weight[k];
        if (w <= 0) continue;
        const auto seg = static_cast<JointId>(vw.joint[k]);
        const int s = core::index(seg);
        if (w > best_w) best_w = w, v.segment = seg;
        // Shared between the frames at the segment's two ends by the position along it.
        const auto child = main_child(seg);
        if (!child) {
          fw[s] += w;
          continue;
        }
        const Vector3d a = model.joints_A[s], b = model.joints_A[core::index(*child)];
        const double len2 = (b - a).squaredNorm();
        const double u = len2 > 0 ? std::clamp((xa - a).dot(b - a) / len2, 0.0, 1.0) : 0.0;
        fw[s] += w * (1 - u);
        fw[core::index(*child)] += w * u;
      }
      // The four largest, renormalised.
      std::array<int, kFrames> order{};
      for (int j = 0; j < kFrames; ++j) order[j] = j;
      std::partial_sort(order.begin(), order.begin() + kBlend, order.end(), [&](int a, int b) { return fw[a] > fw[b]; });
      double sum = 0;
      for (int k = 0; k < kBlend; ++k) sum += fw[order[k]];
      for (int k = 0; k < kBlend; ++k) {
        v.frame[k] = order[k];
        v.w[k] = sum > 0 ? fw[order[k]] / sum : (k == 0 ? 1.0 : 0.0);
      }
      v.allowance = allowance_of(v.segment, o);
      P.v.push_back(v);
    }
  }
  if (P.v.empty()) return make_error("skin registration: the model has no skin");
  // The skin posed by `pose`: the frames at its joints, each vertex with its blend and inverse.
  auto pose_model = [&](const track::Pose& pose) -> Status {
    const auto X_DA = anatomy::skinning_transforms(model, pose);
    const core::JointPositions joints_D = track::forward_kinematics(pose, model.skeleton);
    for (int j = 0; j < kFrames; ++j) {
      P.c[j] = joints_D[j];
      // Scale axes: along the bone to the segment's main child (its length is the calibrated
      // skeleton's; a leaf's own y axis), across it in the image plane, and across it in depth
      // (which one view cannot see: the front alone does not tell a deeper body standing
      // farther back from a shallower one nearer).
      const Matrix3d R = pose.q_world[j].toRotationMatrix();
      const auto child = main_child(static_cast<JointId>(j));
      const Vector3d u = child ? Vector3d((joints_D[core::index(*child)] - joints_D[j]).normalized()) : Vector3d(R.col(1));
      const Vector3d view = joints_D[j].normalized();
      Vector3d w = view - view.dot(u) * u;
      if (w.norm() < 0.2) {  // the bone points at the camera: any axis across it
        const Vector3d e = R.col(std::abs(R.col(0).dot(u)) < 0.5 ? 0 : 2);
        w = e - e.dot(u) * u;
      }
      w.normalize();
      P.B[j].col(0) = u;
      P.B[j].col(1) = w.cross(u);
      P.B[j].col(2) = w;
    }
    P.c_g = joints_D[core::index(JointId::SpineMid)];
    for (Vertex& v : P.v) {
      Matrix3d M = Matrix3d::Zero();
      Vector3d mt = Vector3d::Zero();
      for (int k = 0; k < anatomy::kMaxInfluences; ++k) {
        const double w = v.skin.weight[k];
        if (w <= 0) continue;
        M += w * X_DA[v.skin.joint[k]].linear();
        mt += w * X_DA[v.skin.joint[k]].translation();
      }
      if (std::abs(M.determinant()) < 1e-6) return make_error("skin registration: a skin vertex's blend is singular");
      v.x = M * v.xa + mt;
      v.M_inv = M.inverse();
      v.m = mt;
    }
    return Status{};
  };
  if (Status st = pose_model(kinect_pose); !st) return st.error();

  CloudAdaptor adaptor{&target.cloud_D};
  CloudTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(12));

  State s;
  SkinRegistration out;
  std::vector<Vector3d> placed(P.v.size()), normals(P.v.size());
  auto update_placed = [&] {
    for (std::size_t i = 0; i < P.v.size(); ++i) placed[i] = place(P, s, deform(P, s, P.v[i]));
    std::fill(normals.begin(), normals.end(), Vector3d::Zero());
    for (const auto& tri : P.triangles) {
      const Vector3d n = (placed[tri[1]] - placed[tri[0]]).cross(placed[tri[2]] - placed[tri[0]]);
      for (int k = 0; k < 3; ++k) normals[tri[k]] += n;
    }
    for (auto& n : normals) n.normalize();
  };
  struct CloudPair {
    int vertex;
    std::size_t point;
  };
  auto cloud_pairs = [&] {
    std::vector<CloudPair> pairs;
    for (std::size_t i = 0; i < P.v.size(); ++i) {
      const Vector3d& p = placed[i];
      if (!normals[i].allFinite() || normals[i].dot(p.normalized()) > -0.2) continue;  // faces away from the camera
      std::size_t idx = 0;
      double d2 = 0;
      if (tree.knnSearch(p.data(), 1, &idx, &d2) != 1) continue;
      if (d2 > o.max_correspondence_m * o.max_correspondence_m) continue;
      if (normals[i].dot(target.normal_D[idx]) < 0.3) continue;
      if (!target.edge.empty() && target.edge[idx]) continue;  // beyond the cloud's edge
      pairs.push_back({static_cast<int>(i), idx});
    }
    return pairs;
  };
  const double wk = 1.0 / (o.keypoint_sd_m * o.keypoint_sd_m);
  // A spring to a clothed target: the skin belongs the garment's allowance beneath its surface.
  // `outward` is n·(p − q), m, positive when the skin point lies outside the garment.
  auto clothed = [](double outward, double allowance) { return outward + allowance; };

  auto energies = [&](const std::string& stage, const std::vector<KeyPair>& kp, const std::vector<CloudPair>& cp) {
    EnergyResiduals e;
    e.stage = stage;
    double ss = 0;
    for (int j = 0; j < kFrames; ++j) ss += s.t[j].squaredNorm();
    e.skeleton_mm = 1e3 * std::sqrt(ss / kFrames);
    double sk = 0;
    for (const auto& k : kp) {
      const double r = clothed(k.n.dot(point_of(k.at, placed) - k.target), P.v[k.at.a].allowance);
      sk += r * r;
    }
    e.keypoints = static_cast<int>(kp.size());
    e.keypoint_mm = kp.empty() ? 0.0 : 1e3 * std::sqrt(sk / kp.size());
    double sc = 0;
    for (const auto& c : cp) {
      const Vector3d& n = target.normal_D[c.point];
      const double r = clothed(n.dot(placed[c.vertex] - target.cloud_D[c.point]), P.v[c.vertex].allowance);
      sc += r * r;
    }
    e.cloud_pairs = static_cast<int>(cp.size());
    e.cloud_mm = cp.empty() ? 0.0 : 1e3 * std::sqrt(sc / cp.size());
    return e;
  };

  update_placed();
  out.stages.push_back(energies("skeleton", key_pairs(P, s, target.key_points, placed), cloud_pairs()));

  // ── The key frame's pose refined first (articulated ICP, the skin rigid on its bones) ──
  // The Kinect skeleton that poses the model is off the body by centimetres and degrees.
  // Fitting the frames to it as it is would bake that error into the skin's shape (a frame
  // turned to follow an arm the skeleton places wrongly), so the pose is fitted first.
  // Parameters: the root's shift, then a rotation after each joint's q_local.
  constexpr int kPoseParams = 3 + 3 * kFrames;
  auto corrected = [&](const Eigen::VectorXd& th) {
    track::Pose p = kinect_pose;
    p.p_root += th.segment<3>(0);
    for (JointId j : core::topological_order()) {
      const int i = core::index(j);
      p.q_local[i] = p.q_local[i] * Eigen::Quaterniond(exp_so3(th.segment<3>(3 + 3 * i)));
      const auto par = core::parent(j);
      p.q_world[i] = par ? p.q_world[core::index(*par)] * p.q_local[i] : p.q_local[i];
    }
    return p;
  };
  Eigen::VectorXd pose_sd = Eigen::VectorXd::Constant(kPoseParams, o.pose_rotation_sd_rad);
  pose_sd.head<3>().setConstant(o.pose_shift_sd_m);
  auto pose_residuals = [&](const Eigen::VectorXd& th, const std::vector<KeyPair>& kp,
                            const std::vector<CloudPair>& cp, double wc) {
    const auto X = anatomy::skinning_transforms(model, corrected(th));
    auto posed = [&](const Vertex& v) {
      Vector3d x = Vector3d::Zero();
      for (int k = 0; k < anatomy::kMaxInfluences; ++k) {
        if (v.skin.weight[k] > 0) x += v.skin.weight[k] * (X[v.skin.joint[k]] * v.xa);
      }
      return x;
    };
    Eigen::VectorXd r(static_cast<Eigen::Index>(kp.size() + cp.size()) + kPoseParams);
    Eigen::Index n = 0;
    for (const auto& k : kp) {
      const Vector3d x = (1 - k.at.t) * posed(P.v[k.at.a]) + k.at.t * posed(P.v[k.at.b]);
      const double q = clothed(k.n.dot(x - k.target), P.v[k.at.a].allowance);
      const bool far = std::abs(q) > o.max_correspondence_m;
      r[n++] = far ? 0.0 : q * std::sqrt(wk);
    }
    for (const auto& c : cp) {
      const Vector3d& nq = target.normal_D[c.point];
      const double q = clothed(nq.dot(posed(P.v[c.vertex]) - target.cloud_D[c.point]), P.v[c.vertex].allowance);
      r[n++] = std::abs(q) > o.max_correspondence_m ? 0.0 : q * std::sqrt(wc);
    }
    r.tail(kPoseParams) = th.cwiseQuotient(pose_sd);
    return r;
  };
  Eigen::VectorXd th = Eigen::VectorXd::Zero(kPoseParams);
  double pose_lambda = 1e-3;
  for (int it = 0; it < o.pose_iterations; ++it) {
    const std::vector<KeyPair> kp = key_pairs(P, s, target.key_points, placed);
    const std::vector<CloudPair> cp = cloud_pairs();
    const double wc = cp.empty() ? 0.0 : 1.0 / (o.cloud_sd_m * o.cloud_sd_m) * std::min(1.0, 1000.0 / cp.size());
    const Eigen::VectorXd r0 = pose_residuals(th, kp, cp, wc);
    Eigen::MatrixXd J(r0.size(), kPoseParams);
    for (int p = 0; p < kPoseParams; ++p) {  // forward differences: 78 cheap evaluations
      Eigen::VectorXd t2 = th;
      t2[p] += 1e-6;
      J.col(p) = (pose_residuals(t2, kp, cp, wc) - r0) / 1e-6;
    }
    const Eigen::MatrixXd H = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r0;
    bool accepted = false;
    for (int tries = 0; tries < 6 && !accepted; ++tries) {
      Eigen::MatrixXd A = H;
      A.diagonal() += pose_lambda * H.diagonal() + Eigen::VectorXd::Constant(kPoseParams, 1e-9);
      const Eigen::VectorXd next = th + A.ldlt().solve(-g);
      if (next.allFinite() && pose_residuals(next, kp, cp, wc).squaredNorm() <= r0.squaredNorm()) {
        th = next;
        accepted = true;
        pose_lambda = std::max(1e-6, pose_lambda / 3);
      } else {
        pose_lambda *= 10;
      }
    }
    if (Status st = pose_model(corrected(th)); !st) return st.error();
    update_placed();
  }
  out.pose_shift_mm = 1e3 * th.head<3>().norm();
  for (int j = 0; j < kFrames; ++j) {
    out.pose_rotation_deg_max = std::max(out.pose_rotation_deg_max, th.segment<3>(3 + 3 * j).norm() * 180.0 / M_PI);
  }
  out.stages.push_back(energies("pose", key_pairs(P, s, target.key_points, placed), cloud_pairs()));

  Eigen::MatrixXd H(kParams, kParams);
  Eigen::VectorXd g(kParams);
  const int total = o.keypoint_iterations + o.cloud_iterations;
  double lambda = 1e-3;
  const double ws = 1.0 / (o.skeleton_sd_m * o.skeleton_sd_m), wr = 1.0 / (o.rotation_sd_rad * o.rotation_sd_rad),
               wsg_trunk = 1.0 / (o.log_scale_sd * o.log_scale_sd),
               wsg_limb = 1.0 / (o.limb_log_scale_sd * o.limb_log_scale_sd),
               wsg_along = 1.0 / (o.log_scale_along_sd * o.log_scale_along_sd),
               wsg_depth_all = 1.0 / (o.log_scale_depth_sd * o.log_scale_depth_sd);
  // Per frame: the scale prior's weight, and a stiffness on all its priors (the limbs' frames
  // held where they are unless options.fit_limbs).
  std::array<double, kFrames> wsg{}, wsg_depth{}, stiff{};
  for (int j = 0; j < kFrames; ++j) {
    const bool trunk = anatomy::region_of(static_cast<JointId>(j)) == anatomy::Region::HeadTorso;
    wsg[j] = trunk ? wsg_trunk : wsg_limb;
    wsg_depth[j] = wsg_depth_all;
    stiff[j] = trunk || o.fit_limbs ? 1.0 : 1e4;
  }
  // The placement: the pose stage has placed the body, so only a small rigid adjustment.
  const double wgt = 1.0 / (0.02 * 0.02), wgr = 1.0 / (0.01 * 0.01);
  // The weighted residuals with fixed correspondences, for the step and for its acceptance.
  // `visit(skin point, n, r, w)` is called for each spring; returns the priors' cost.
  auto springs = [&](const State& st, const std::vector<KeyPair>& kp, const std::vector<CloudPair>& cp, double wc,
                     const auto& visit) {
    for (const auto& k : kp) {
      const Vector3d p = (1 - k.at.t) * place(P, st, deform(P, st, P.v[k.at.a])) +
                         k.at.t * place(P, st, deform(P, st, P.v[k.at.b]));
      const double r = clothed(k.n.dot(p - k.target), P.v[k.at.a].allowance);
      if (std::abs(r) > o.max_correspondence_m) continue;  // matched to the wrong outline
      visit(k.at, k.n, r, wk);
    }
    for (const auto& c : cp) {
      const Vector3d& n = target.normal_D[c.point];
      const Vector3d p = place(P, st, deform(P, st, P.v[c.vertex]));
      const double r = clothed(n.dot(p - target.cloud_D[c.point]), P.v[c.vertex].allowance);
      if (std::abs(r) > o.max_correspondence_m) continue;
      visit(SkinPoint{c.vertex, c.vertex, 0.0}, n, r, wc);
    }
    double prior = wgt * st.t_g.squaredNorm() + wgr * st.r_g.squaredNorm();
    for (int j = 0; j < kFrames; ++j) {
      prior += stiff[j] * (ws * st.t[j].squaredNorm() + wr * st.r[j].squaredNorm() +
                           wsg_along * st.sigma[j][0] * st.sigma[j][0] + wsg[j] * st.sigma[j][1] * st.sigma[j][1] +
                           wsg_depth[j] * st.sigma[j][2] * st.sigma[j][2]);
    }
    return prior;
  };
  auto cost_of = [&](const State& st, const std::vector<KeyPair>& kp, const std::vector<CloudPair>& cp, double wc) {
    double c = 0;
    c += springs(st, kp, cp, wc, [&](const SkinPoint&, const Vector3d&, double r, double w) { c += w * r * r; });
    return c;
  };
  for (int it = 0; it < total; ++it) {
    const bool use_cloud = it >= o.keypoint_iterations;
    const std::vector<KeyPair> kp = key_pairs(P, s, target.key_points, placed);
    const std::vector<CloudPair> cp = use_cloud ? cloud_pairs() : std::vector<CloudPair>{};
    // The cloud's weight is per vertex, divided among them so the whole cloud counts as much as
    // 1000 independent points (neighbouring vertices see the same sensor error).
    const double wc = cp.empty() ? 0.0 : 1.0 / (o.cloud_sd_m * o.cloud_sd_m) * std::min(1.0, 1000.0 / cp.size());
    H.setZero();
    g.setZero();
    springs(s, kp, cp, wc, [&](const SkinPoint& sp, const Vector3d& n, double r, double w) { accumulate(P, s, sp, n, r, w, H, g); });
    // E_skeleton and the priors (diagonal).
    for (int a = 0; a < 3; ++a) {
      H(a, a) += wgt, g[a] += wgt * s.t_g[a];
      H(3 + a, 3 + a) += wgr, g[3 + a] += wgr * s.r_g[a];
    }
    for (int j = 0; j < kFrames; ++j) {
      const int base = kGlobal + j * kFrameDofs;
      for (int a = 0; a < 3; ++a) {
        H(base + a, base + a) += stiff[j] * ws, g[base + a] += stiff[j] * ws * s.t[j][a];
        H(base + 3 + a, base + 3 + a) += stiff[j] * wr, g[base + 3 + a] += stiff[j] * wr * s.r[j][a];
        const double w_sigma = stiff[j] * (a == 0 ? wsg_along : a == 1 ? wsg[j] : wsg_depth[j]);
        H(base + 6 + a, base + 6 + a) += w_sigma, g[base + 6 + a] += w_sigma * s.sigma[j][a];
      }
    }
    const double cost = cost_of(s, kp, cp, wc);
    // Levenberg–Marquardt: a step is taken only when it lowers the cost.
    bool accepted = false;
    for (int tries = 0; tries < 6 && !accepted; ++tries) {
      Eigen::MatrixXd A = H;
      A.diagonal() += lambda * H.diagonal() + Eigen::VectorXd::Constant(kParams, 1e-9);
      const Eigen::VectorXd delta = A.ldlt().solve(-g);
      if (!delta.allFinite()) break;
      State next = s;
      next.t_g += delta.segment<3>(0);
      next.R_g = exp_so3(delta.segment<3>(3)) * s.R_g;
      const Eigen::AngleAxisd ag(next.R_g);
      next.r_g = ag.angle() * ag.axis();
      for (int j = 0; j < kFrames; ++j) {
        const int base = kGlobal + j * kFrameDofs;
        next.t[j] += delta.segment<3>(base);
        next.R[j] = exp_so3(delta.segment<3>(base + 3)) * s.R[j];
        const Eigen::AngleAxisd aa(next.R[j]);
        next.r[j] = aa.angle() * aa.axis();
        next.sigma[j] += delta.segment<3>(base + 6);
      }
      const double c = cost_of(next, kp, cp, wc);
      if (std::isfinite(c) && c <= cost) {
        s = next;
        accepted = true;
        lambda = std::max(1e-6, lambda / 3);
      } else {
        lambda *= 10;
      }
    }
    update_placed();
    ++out.iterations;
    if (it + 1 == o.keypoint_iterations) {
      out.stages.push_back(energies("keypoint", key_pairs(P, s, target.key_points, placed), cloud_pairs()));
    }
  }
  out.stages.push_back(energies("cloudpoint", key_pairs(P, s, target.key_points, placed), cloud_pairs()));

  // Back to the bind pose, without the placement: A = M⁻¹ (x' − m).
  out.skin_A.resize(P.v.size());
  double sum = 0;
  for (std::size_t i = 0; i < P.v.size(); ++i) {
    const Vertex& v = P.v[i];
    const Vector3d a = v.M_inv * (deform(P, s, v) - v.m);
    out.skin_A[i] = a.cast<float>();
    const double d = 1e3 * (a - v.xa).norm();
    sum += d;
    out.max_displacement_mm = std::max(out.max_displacement_mm, d);
  }
  out.mean_displacement_mm = sum / static_cast<double>(P.v.size());
  for (int j = 0; j < kFrames; ++j) {
    FrameChange f;
    f.joint = static_cast<JointId>(j);
    f.scale = s.sigma[j].array().exp();
    f.translation_mm = 1e3 * s.t[j].norm();
    f.rotation_deg = s.r[j].norm() * 180.0 / M_PI;
    out.frames.push_back(f);
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return out;
}

Status apply_skin(anatomy::AnatomyModel& model, const std::vector<Eigen::Vector3f>& skin_A) {
  std::size_t n = 0;
  for (const auto& st : model.structures) {
    if (st.system == anatomy::System::Skin) n += st.mesh.positions.size();
  }
  if (n != skin_A.size()) {
    return make_error("apply_skin: ", skin_A.size(), " positions for a skin of ", n, " vertices");
  }
  std::size_t i = 0;
  for (auto& st : model.structures) {
    if (st.system != anatomy::System::Skin) continue;
    for (auto& p : st.mesh.positions) p = skin_A[i++];
    st.mesh.compute_normals();
  }
  return Status{};
}

}  // namespace anatomirror::calibrate
