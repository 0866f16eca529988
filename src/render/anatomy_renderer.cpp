#include "anatomirror/render/anatomy_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include "anatomirror/core/dual_quaternion.hpp"
#include "render/gl_util.hpp"

namespace anatomirror::render {

using anatomy::kRegionCount;
using anatomy::kSystemCount;
using detail::Buffer;
using detail::Framebuffer;
using detail::Program;
using detail::Renderbuffer;
using detail::Texture;
using detail::VertexArray;

namespace {

/// One vertex as uploaded (locations match shaders/skinning.glsl).
struct GpuVertex {
  float p_A[3];
  float n_A[3];
  float weight[4];
  std::uint8_t joint[4];
  std::uint32_t structure;
};
static_assert(sizeof(GpuVertex) == 48);

/// A range of the index buffer: the structures of one region and one system.
struct DrawRange {
  std::size_t first = 0;  ///< first index
  std::size_t count = 0;  ///< index count
};

/// One skinned vertex as transform feedback writes it (feedback.vert).
struct SkinnedVertex {
  float p_D[3];
  float n_D[3];
};
static_assert(sizeof(SkinnedVertex) == 24);

/// Uniform locations of the renderer's programs (-1 where a program lacks one).
struct SkinProgram {
  Program program;
  GLint X_DA = -1, dq_real = -1, dq_dual = -1, skinning = -1, X_KD = -1, projection = -1;
  std::uint64_t pose_version = 0;  ///< pose last uploaded to this program

  void locate() {
    const GLuint p = program.get();
    X_DA = glGetUniformLocation(p, "u_X_DA");
    dq_real = glGetUniformLocation(p, "u_dq_real");
    dq_dual = glGetUniformLocation(p, "u_dq_dual");
    skinning = glGetUniformLocation(p, "u_skinning");
    X_KD = glGetUniformLocation(p, "u_X_KD");
    projection = glGetUniformLocation(p, "u_projection");
  }
};

std::uint32_t hash32(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

bool in_unit(float x) { return x >= 0.0f && x <= 1.0f; }

}  // namespace

Status RenderSettings::validate() const {
  if (!(near_m > 0.0) || !std::isfinite(near_m)) {
    return make_error("RenderSettings::near_m = ", near_m, ". Violated constraint: near_m > 0");
  }
  if (!(far_m > near_m) || !std::isfinite(far_m)) {
    return make_error("RenderSettings::far_m = ", far_m, ". Violated constraint: far_m > near_m = ", near_m);
  }
  if (!in_unit(variation)) {
    return make_error("RenderSettings::variation = ", variation, ". Violated constraint: 0 <= variation <= 1");
  }
  for (int s = 0; s < kSystemCount; ++s) {
    for (int c = 0; c < 4; ++c) {
      if (!in_unit(colours[s][c])) {
        return make_error("RenderSettings::colours[", std::string(anatomy::name(static_cast<anatomy::System>(s))),
                          "][", c, "] = ", colours[s][c], ". Violated constraint: in [0, 1]");
      }
    }
  }
  for (std::size_t i = 0; i < structure_colours.size(); ++i) {
    for (int c = 0; c < 4; ++c) {
      if (!in_unit(structure_colours[i][c])) {
        return make_error("RenderSettings::structure_colours[", i, "][", c, "] = ", structure_colours[i][c],
                          ". Violated constraint: in [0, 1]");
      }
    }
  }
  if (camera.width <= 0 || camera.height <= 0 || !(camera.fx > 0) || !(camera.fy > 0)) {
    return make_error("RenderSettings::camera: ", camera.width, " x ", camera.height, " px, fx = ", camera.fx,
                      ", fy = ", camera.fy, ". Violated constraint: all > 0");
  }
  return {};
}

core::CameraModel scale_camera(const core::CameraModel& camera, int width, int height) {
  core::CameraModel c = camera;
  if (width <= 0 || height <= 0 || camera.width <= 0 || camera.height <= 0) return c;
  const double sx = double(width) / camera.width;
  const double sy = double(height) / camera.height;
  c.width = width;
  c.height = height;
  c.fx = camera.fx * sx;
  c.fy = camera.fy * sy;
  c.cx = (camera.cx + 0.5) * sx - 0.5;
  c.cy = (camera.cy + 0.5) * sy - 0.5;
  return c;
}

struct AnatomyRenderer::Impl {
  int width = 0;
  int height = 0;

  // Model
  struct StructureInfo {
    anatomy::System system;
    anatomy::Region region;
  };
  std::vector<StructureInfo> structures;
  std::vector<std::size_t> vertex_offsets;  // structure count + 1
  std::array<std::array<DrawRange, kSystemCount>, kRegionCount> ranges{};
  VertexArray vao;
  Buffer vbo;
  Buffer ibo;
  Buffer colour_buffer;  // texture buffer: per-structure straight RGBA32F
  Texture colour_texture;
  std::array<Rgba, kSystemCount> uploaded_colours{};
  float uploaded_variation = -1.0f;
  std::vector<Rgba> uploaded_structure_colours;

  // Pose
  std::array<float, core::kJointCount * 16> X_DA{};
  // Per region and segment, the bind-pose box (A) of the region's vertices weighted to it:
  // where that segment's transform can take them (the region layers' clear rectangles).
  std::array<std::array<Eigen::AlignedBox3d, core::kJointCount>, kRegionCount> bind_boxes;
  std::array<float, core::kJointCount * 4> dq_real{};
  std::array<float, core::kJointCount * 4> dq_dual{};
  std::uint64_t pose_version = 1;

  // Programs
  SkinProgram anatomy;
  GLint anatomy_colour_sampler = -1;
  SkinProgram pick;
  SkinProgram feedback;
  Program skeleton;
  GLint skeleton_X_KD = -1, skeleton_projection = -1, skeleton_point_size = -1, skeleton_points = -1;

  // Targets: five region layers (array textures) and the combined image.
  Texture layer_colour;  // RGBA8, 5 layers
  Texture layer_depth;   // DEPTH_COMPONENT32F, 5 layers
  std::array<Framebuffer, kRegionCount> layer_fbo;
  // Window rectangles (x0, y0, x1, y1) each layer drew into last: all outside it is clear.
  using Rect = std::array<int, 4>;
  std::array<Rect, kRegionCount> layer_drawn, secondary_drawn;
  Texture combined_colour;
  Texture combined_depth;
  Framebuffer combined_fbo;
  // The vertices skinned for the last render (transform feedback), drawn by every pass.
  Buffer skinned_vbo;
  VertexArray skinned_vao;
  // Picking (made on first use)
  Renderbuffer pick_id;
  Renderbuffer pick_depth;
  Framebuffer pick_fbo;
  // Skeleton
  VertexArray skeleton_vao;
  Buffer skeleton_vbo;
  // Transform feedback for skinned_positions (kept apart from skinned_vbo, which pick uses)
  Buffer feedback_buffer;
  std::size_t feedback_capacity = ~std::size_t{0};
  std::size_t skinned_capacity = ~std::size_t{0};

  // Secondary region layers (another size, e.g. the depth camera's grid), drawn from the
  // vertices skinned by the last render().
  int secondary_width = 0, secondary_height = 0;
  Texture secondary_colour, secondary_depth;
  std::array<Framebuffer, kRegionCount> secondary_fbo;
  bool secondary_valid = false;
  RenderSettings secondary_last;
  std::uint64_t skinned_pose_version = 0;  // pose_version the skinned vertices are of
  anatomy::Skinning skinned_method = anatomy::Skinning::DualQuaternion;

  // Last render
  bool rendered = false;
  bool layers_valid = false;
  bool combined_valid = false;
  RenderSettings last;
  std::array<float, 16> projection{};
  std::array<float, 16> X_KD{};

  void upload_pose(SkinProgram& p) {
    if (p.pose_version == pose_version || p.X_DA < 0) return;
    glUniformMatrix4fv(p.X_DA, core::kJointCount, GL_FALSE, X_DA.data());
    glUniform4fv(p.dq_real, core::kJointCount, dq_real.data());
    glUniform4fv(p.dq_dual, core::kJointCount, dq_dual.data());
    p.pose_version = pose_version;
  }

  void use_skin_program(SkinProgram& p, anatomy::Skinning method) {
    glUseProgram(p.program.get());
    upload_pose(p);
    if (p.skinning >= 0) glUniform1i(p.skinning, method == anatomy::Skinning::Linear ? 0 : 1);
    if (p.X_KD >= 0) glUniformMatrix4fv(p.X_KD, 1, GL_FALSE, X_KD.data());
    if (p.projection >= 0) glUniformMatrix4fv(p.projection, 1, GL_FALSE, projection.data());
  }

  void update_colours(const RenderSettings& s) {
    if (s.colours == uploaded_colours && s.variation == uploaded_variation &&
        s.structure_colours == uploaded_structure_colours) {
      return;
    }
    std::vector<float> rgba(structures.size() * 4);
    const Rgba brown{0.50f, 0.27f, 0.18f, 1.0f};
    for (std::size_t i = 0; i < structures.size(); ++i) {
      const Rgba& base = s.colours[static_cast<int>(structures[i].system)];
      const float h = float(hash32(static_cast<std::uint32_t>(i) + 0x9e3779b9U) >> 8) / float(1 << 24);
      for (int c = 0; c < 3; ++c) {
        float v = base[c];
        if (structures[i].system == anatomy::System::Organ) {
          v += s.variation * h * (brown[c] - v);
        } else if (structures[i].system != anatomy::System::Skin) {
          v *= 1.0f + 0.3f * s.variation * (h - 0.5f);
        }
        rgba[i * 4 + c] = std::clamp(v, 0.0f, 1.0f);
      }
      rgba[i * 4 + 3] = base[3];
      if (i < s.structure_colours.size()) {
        for (int c = 0; c < 4; ++c) rgba[i * 4 + c] = s.structure_colours[i][c];
      }
    }
    glBindBuffer(GL_TEXTURE_BUFFER, colour_buffer.get());
    glBufferData(GL_TEXTURE_BUFFER, static_cast<GLsizeiptr>(std::max<std::size_t>(rgba.size(), 4) * sizeof(float)),
                 rgba.empty() ? nullptr : rgba.data(), GL_DYNAMIC_DRAW);
    glBindBuffer(GL_TEXTURE_BUFFER, 0);
    uploaded_colours = s.colours;
    uploaded_variation = s.variation;
    uploaded_structure_colours = s.structure_colours;
  }

  void set_camera(const RenderSettings& s) { set_camera(s, width, height); }
  void set_camera(const RenderSettings& s, int target_width, int target_height) {
    const core::CameraModel& c = s.camera;
    const double W = target_width;
    const double H = target_height;
    const double n = s.near_m;
    const double f = s.far_m;
    const double mx = s.mirror ? 1.0 : -1.0;
    // Column-major K → clip. Window x = u + ½ and window y = v + ½ (row 0 at the image top, so
    // glReadPixels needs no flip); mirror = false maps u to W − 1 − u.
    Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
    P(0, 0) = mx * 2.0 * c.fx / W;
    P(0, 2) = mx * (2.0 * (c.cx + 0.5) / W - 1.0);
    P(1, 1) = -2.0 * c.fy / H;
    P(1, 2) = 2.0 * (c.cy + 0.5) / H - 1.0;
    P(2, 2) = (f + n) / (f - n);
    P(2, 3) = -2.0 * f * n / (f - n);
    P(3, 2) = 1.0;
    Eigen::Matrix4d X = Eigen::Matrix4d::Identity();
    X.topLeftCorner<3, 3>() = c.R_KD;
    X.topRightCorner<3, 1>() = c.t_KD;
    Eigen::Map<Eigen::Matrix4f>(projection.data()) = P.cast<float>();
    Eigen::Map<Eigen::Matrix4f>(X_KD.data()) = X.cast<float>();
  }

  /// Draws the visible systems of regions [first, last) (opaque systems of all of them first,
  /// then the translucent ones), with the program and vertex array bound.
  void draw_regions(int first, int last, const RenderSettings& s, bool blend_translucent) {
    for (int pass = 0; pass < 2; ++pass) {
      for (int region = first; region < last; ++region) {
        for (int sys = 0; sys < kSystemCount; ++sys) {
          const DrawRange& r = ranges[region][sys];
          if (!s.systems[sys] || r.count == 0) continue;
          const bool translucent = s.colours[sys][3] < 1.0f;
          if (translucent != (pass == 1)) continue;
          if (translucent && blend_translucent) {
            glEnable(GL_BLEND);
          } else {
            glDisable(GL_BLEND);
          }
          glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(r.count), GL_UNSIGNED_INT,
                         reinterpret_cast<const void*>(r.first * sizeof(std::uint32_t)));
        }
      }
    }
    glDisable(GL_BLEND);
  }

  /// The window rectangle region `region` can cover in a target of W × H for the current
  /// pose: each of its segments' bind boxes as a sphere, moved by the segment's transform and
  /// projected (a blended vertex lies in the hull of its segments' images, and a straight line
  /// projects to one), 10 % and 8 px more for dual-quaternion bulges and rounding. The whole
  /// target when a sphere reaches behind the camera.
  Rect region_rect(int region, const RenderSettings& s, int W, int H) const {
    const core::CameraModel& c = s.camera;
    double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
    for (int j = 0; j < core::kJointCount; ++j) {
      const Eigen::AlignedBox3d& b = bind_boxes[region][j];
      if (b.isEmpty()) continue;
      const Eigen::Matrix4d X = Eigen::Map<const Eigen::Matrix4f>(X_DA.data() + 16 * j).cast<double>();
      const Eigen::Vector3d centre_D = X.topLeftCorner<3, 3>() * b.center() + X.topRightCorner<3, 1>();
      const double radius = 1.1 * 0.5 * b.diagonal().norm() + 0.01;
      const Eigen::Vector3d centre_K = c.R_KD * centre_D + c.t_KD;
      if (centre_K.z() - radius < std::max(s.near_m, 0.05)) return {0, 0, W, H};
      const double u = c.fx * centre_K.x() / centre_K.z() + c.cx, v = -c.fy * centre_K.y() / centre_K.z() + c.cy;
      const double r_px = std::max(c.fx, c.fy) * radius / (centre_K.z() - radius) + 8.0;
      const double wx = s.mirror ? u : W - 1 - u;  // window x (see set_camera); window y = v
      x0 = std::min(x0, wx - r_px), x1 = std::max(x1, wx + r_px);
      y0 = std::min(y0, v - r_px), y1 = std::max(y1, v + r_px);
    }
    if (x1 < x0) return {0, 0, 0, 0};
    auto clamp = [](double x, int hi) { return static_cast<int>(std::clamp(x, 0.0, static_cast<double>(hi))); };
    return {clamp(std::floor(x0), W), clamp(std::floor(y0), H), clamp(std::ceil(x1), W), clamp(std::ceil(y1), H)};
  }

  /// Clears each region layer's framebuffer and draws that region into it (program and vertex
  /// array bound): the primary layers and the secondary ones alike. Only what the region drew
  /// last time and can cover now is cleared (scissored): measured, 1–2 ms a frame less than
  /// clearing five 1080p colour and depth layers whole on llvmpipe (docs/BENCHMARKS.md).
  void draw_layers(const std::array<Framebuffer, kRegionCount>& fbos, std::array<Rect, kRegionCount>& drawn,
                   const RenderSettings& s, int W, int H) {
    const float clear_colour[4] = {0, 0, 0, 0};
    const float clear_depth = 1.0f;
    for (int region = 0; region < kRegionCount; ++region) {
      glBindFramebuffer(GL_FRAMEBUFFER, fbos[region].get());
      const Rect now = region_rect(region, s, W, H), before = drawn[region];
      const Rect clear{std::min(now[0], before[0]), std::min(now[1], before[1]), std::max(now[2], before[2]),
                       std::max(now[3], before[3])};
      if (clear[2] > clear[0] && clear[3] > clear[1]) {
        glEnable(GL_SCISSOR_TEST);
        glScissor(clear[0], clear[1], clear[2] - clear[0], clear[3] - clear[1]);
        glClearBufferfv(GL_COLOR, 0, clear_colour);
        glClearBufferfv(GL_DEPTH, 0, &clear_depth);
        glDisable(GL_SCISSOR_TEST);
      }
      // Nothing is drawn outside `now` (the scissor only makes sure of it).
      if (now[2] > now[0] && now[3] > now[1]) {
        glEnable(GL_SCISSOR_TEST);
        glScissor(now[0], now[1], now[2] - now[0], now[3] - now[1]);
        draw_regions(region, region + 1, s, true);
        glDisable(GL_SCISSOR_TEST);
        drawn[region] = now;
      } else {
        drawn[region] = {0, 0, 0, 0};
      }
    }
  }

  /// Skins every vertex by `method` for the current pose into `buffer` (SkinnedVertex each).
  void skin_into(Buffer& buffer, std::size_t& capacity, anatomy::Skinning method) {
    const std::size_t n = vertex_offsets.back();
    if (buffer.get() == 0) buffer = detail::make_buffer();
    glBindBuffer(GL_TRANSFORM_FEEDBACK_BUFFER, buffer.get());
    if (capacity != n) {
      glBufferData(GL_TRANSFORM_FEEDBACK_BUFFER, static_cast<GLsizeiptr>(std::max<std::size_t>(n, 1) * sizeof(SkinnedVertex)),
                   nullptr, GL_DYNAMIC_COPY);
      capacity = n;
    }
    glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, buffer.get());
    use_skin_program(feedback, method);
    glBindVertexArray(vao.get());
    // A surfaceless context has no default framebuffer; a draw needs a complete one even
    // with rasterisation discarded.
    glBindFramebuffer(GL_FRAMEBUFFER, combined_fbo.get());
    glEnable(GL_RASTERIZER_DISCARD);
    if (n > 0) {
      glBeginTransformFeedback(GL_POINTS);
      glDrawArrays(GL_POINTS, 0, static_cast<GLsizei>(n));
      glEndTransformFeedback();
    }
    glDisable(GL_RASTERIZER_DISCARD);
    glBindBufferBase(GL_TRANSFORM_FEEDBACK_BUFFER, 0, 0);
    glBindBuffer(GL_TRANSFORM_FEEDBACK_BUFFER, 0);
    glBindVertexArray(0);
  }

  void set_raster_state(const RenderSettings& s) { set_raster_state(s, width, height); }
  void set_raster_state(const RenderSettings& s, int target_width, int target_height) {
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    if (s.cull_back_faces) {
      glEnable(GL_CULL_FACE);
      glCullFace(GL_BACK);
      // Both image axes are flipped relative to the viewer's (u grows with +x, v with −y): a
      // half turn, so counter-clockwise stays front-facing; mirror = false flips one axis.
      glFrontFace(s.mirror ? GL_CCW : GL_CW);
    } else {
      glDisable(GL_CULL_FACE);
    }
    glBlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    glViewport(0, 0, target_width, target_height);
  }

  Status read(GLuint fbo, ImageRGBA8& colour, DepthImage* depth) { return read(fbo, colour, depth, width, height); }
  Status read(GLuint fbo, ImageRGBA8& colour, DepthImage* depth, int width, int height) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, fbo);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    colour.resize(width, height);
    glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, colour.rgba.data());
    if (depth != nullptr) {
      depth->resize(width, height);
      glReadPixels(0, 0, width, height, GL_DEPTH_COMPONENT, GL_FLOAT, depth->depth_m.data());
      // Window depth d ∈ [0, 1] back to z (m): z_ndc = 2d − 1, z = 2fn / ((f + n) − z_ndc (f − n)).
      const float n = static_cast<float>(last.near_m);
      const float f = static_cast<float>(last.far_m);
      const float a = 2.0f * f * n;
      const float b = f + n;
      const float c = f - n;
      const float inf = std::numeric_limits<float>::infinity();
      float* d = depth->depth_m.data();
      const std::size_t count = depth->depth_m.size();
      for (std::size_t i = 0; i < count; ++i) {
        const float z = a / (b - (2.0f * d[i] - 1.0f) * c);
        d[i] = d[i] >= 1.0f ? inf : z;
      }
    }
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    if (const std::string e = detail::gl_errors(); !e.empty()) return make_error("AnatomyRenderer readback: ", e);
    return {};
  }
};

AnatomyRenderer::AnatomyRenderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
AnatomyRenderer::AnatomyRenderer(AnatomyRenderer&&) noexcept = default;
AnatomyRenderer& AnatomyRenderer::operator=(AnatomyRenderer&&) noexcept = default;
AnatomyRenderer::~AnatomyRenderer() = default;

namespace {

Status validate_structure(const anatomy::Structure& st, std::size_t index) {
  if (Status s = st.mesh.validate(); !s) {
    return make_error("AnatomyRenderer::create: structure ", index, " '", st.name, "': ", s.error().message);
  }
  if (st.weights.size() != st.mesh.positions.size()) {
    return make_error("AnatomyRenderer::create: structure ", index, " '", st.name, "' has ", st.weights.size(),
                      " weight sets for ", st.mesh.positions.size(), " vertices (not rigged?)");
  }
  for (std::size_t v = 0; v < st.weights.size(); ++v) {
    const anatomy::VertexWeights& w = st.weights[v];
    float sum = 0.0f;
    for (int k = 0; k < anatomy::kMaxInfluences; ++k) {
      if (w.joint[k] >= core::kJointCount) {
        return make_error("AnatomyRenderer::create: structure ", index, " '", st.name, "' vertex ", v,
                          " influence ", k, " names joint ", int(w.joint[k]), ". Violated constraint: joint < ",
                          core::kJointCount);
      }
      if (!(w.weight[k] >= 0.0f) || !std::isfinite(w.weight[k])) {
        return make_error("AnatomyRenderer::create: structure ", index, " '", st.name, "' vertex ", v,
                          " influence ", k, " has weight ", w.weight[k], ". Violated constraint: finite, >= 0");
      }
      sum += w.weight[k];
    }
    if (std::abs(sum - 1.0f) > 1e-3f) {
      return make_error("AnatomyRenderer::create: structure ", index, " '", st.name, "' vertex ", v,
                        " weights sum to ", sum, ". Violated constraint: sum = 1 (±1e-3)");
    }
  }
  return {};
}

Status make_target(Texture& colour, Texture& depth, GLenum target, int w, int h, int layers) {
  colour = detail::make_texture();
  depth = detail::make_texture();
  for (int k = 0; k < 2; ++k) {
    glBindTexture(target, k == 0 ? colour.get() : depth.get());
    const GLint internal = k == 0 ? GL_RGBA8 : GL_DEPTH_COMPONENT32F;
    const GLenum format = k == 0 ? GL_RGBA : GL_DEPTH_COMPONENT;
    const GLenum type = k == 0 ? GL_UNSIGNED_BYTE : GL_FLOAT;
    if (target == GL_TEXTURE_2D_ARRAY) {
      glTexImage3D(target, 0, internal, w, h, layers, 0, format, type, nullptr);
    } else {
      glTexImage2D(target, 0, internal, w, h, 0, format, type, nullptr);
    }
    glTexParameteri(target, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(target, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(target, GL_TEXTURE_MAX_LEVEL, 0);
  }
  glBindTexture(target, 0);
  if (const std::string e = detail::gl_errors(); !e.empty()) {
    return make_error("AnatomyRenderer::create: allocating ", w, " x ", h, " x ", layers, " targets failed: ", e);
  }
  return {};
}

Status check_framebuffer(const char* what) {
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    return make_error("AnatomyRenderer: ", what, " framebuffer incomplete (status 0x", std::to_string(status), ")");
  }
  return {};
}

}  // namespace

Result<AnatomyRenderer> AnatomyRenderer::create(const anatomy::AnatomyModel& model, int width, int height) {
  if (glGetString(GL_VERSION) == nullptr) {
    return make_error("AnatomyRenderer::create: no current OpenGL context (make a GlContext current first)");
  }
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  if (width <= 0 || height <= 0 || width > max_size || height > max_size) {
    return make_error("AnatomyRenderer::create: size ", width, " x ", height,
                      " px. Violated constraint: 0 < width, height <= GL_MAX_TEXTURE_SIZE = ", max_size);
  }
  for (std::size_t i = 0; i < model.structures.size(); ++i) {
    if (Status s = validate_structure(model.structures[i], i); !s) return s.error();
  }
  detail::gl_errors();  // drop errors that are not ours

  auto impl = std::make_unique<Impl>();
  Impl& r = *impl;
  r.width = width;
  r.height = height;

  // Vertices in model order; indices grouped by region and then system.
  std::vector<GpuVertex> vertices;
  vertices.reserve(model.vertex_count());
  r.vertex_offsets.push_back(0);
  for (std::size_t i = 0; i < model.structures.size(); ++i) {
    const anatomy::Structure& st = model.structures[i];
    r.structures.push_back({st.system, st.region});
    for (std::size_t v = 0; v < st.mesh.positions.size(); ++v) {
      GpuVertex g{};
      for (int c = 0; c < 3; ++c) {
        g.p_A[c] = st.mesh.positions[v][c];
        g.n_A[c] = st.mesh.normals[v][c];
      }
      for (int k = 0; k < anatomy::kMaxInfluences; ++k) {
        g.weight[k] = st.weights[v].weight[k];
        g.joint[k] = st.weights[v].joint[k];
        if (g.weight[k] > 0 && g.joint[k] < core::kJointCount) {
          r.bind_boxes[int(st.region)][g.joint[k]].extend(st.mesh.positions[v].cast<double>());
        }
      }
      g.structure = static_cast<std::uint32_t>(i);
      vertices.push_back(g);
    }
    r.vertex_offsets.push_back(vertices.size());
  }
  std::vector<std::size_t> order(model.structures.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto& sa = model.structures[a];
    const auto& sb = model.structures[b];
    return std::pair(int(sa.region), int(sa.system)) < std::pair(int(sb.region), int(sb.system));
  });
  std::vector<std::uint32_t> indices;
  indices.reserve(model.triangle_count() * 3);
  for (std::size_t i : order) {
    const anatomy::Structure& st = model.structures[i];
    DrawRange& range = r.ranges[int(st.region)][int(st.system)];
    if (range.count == 0) range.first = indices.size();
    const auto base = static_cast<std::uint32_t>(r.vertex_offsets[i]);
    for (const auto& t : st.mesh.triangles) {
      for (int c = 0; c < 3; ++c) indices.push_back(base + t[c]);
    }
    range.count = indices.size() - range.first;
  }

  r.vao = detail::make_vertex_array();
  r.vbo = detail::make_buffer();
  r.ibo = detail::make_buffer();
  glBindVertexArray(r.vao.get());
  glBindBuffer(GL_ARRAY_BUFFER, r.vbo.get());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(std::max<std::size_t>(vertices.size(), 1) * sizeof(GpuVertex)),
               vertices.empty() ? nullptr : vertices.data(), GL_STATIC_DRAW);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r.ibo.get());
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(std::max<std::size_t>(indices.size(), 1) * sizeof(std::uint32_t)),
               indices.empty() ? nullptr : indices.data(), GL_STATIC_DRAW);
  const auto stride = static_cast<GLsizei>(sizeof(GpuVertex));
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(GpuVertex, p_A)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(GpuVertex, n_A)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offsetof(GpuVertex, weight)));
  glEnableVertexAttribArray(3);
  glVertexAttribIPointer(3, 4, GL_UNSIGNED_BYTE, stride, reinterpret_cast<const void*>(offsetof(GpuVertex, joint)));
  glEnableVertexAttribArray(4);
  glVertexAttribIPointer(4, 1, GL_UNSIGNED_INT, stride, reinterpret_cast<const void*>(offsetof(GpuVertex, structure)));
  glBindVertexArray(0);

  r.colour_buffer = detail::make_buffer();
  r.colour_texture = detail::make_texture();
  r.update_colours(RenderSettings{});
  glBindTexture(GL_TEXTURE_BUFFER, r.colour_texture.get());
  glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, r.colour_buffer.get());
  glBindTexture(GL_TEXTURE_BUFFER, 0);

  // Programs
  {
    auto p = detail::build_program("anatomy.vert", "anatomy.frag", {});
    if (!p) return make_error("AnatomyRenderer::create: ", p.error().message);
    r.anatomy.program = std::move(*p);
    r.anatomy.locate();
    r.anatomy_colour_sampler = glGetUniformLocation(r.anatomy.program.get(), "u_structure_colour");
  }
  {
    auto p = detail::build_program("pick.vert", "pick.frag", {});
    if (!p) return make_error("AnatomyRenderer::create: ", p.error().message);
    r.pick.program = std::move(*p);
    r.pick.locate();
  }
  {
    auto p = detail::build_program("feedback.vert", "", {"skinning.glsl"}, {"f_p_D", "f_n_D"});
    if (!p) return make_error("AnatomyRenderer::create: ", p.error().message);
    r.feedback.program = std::move(*p);
    r.feedback.locate();
  }
  {
    auto p = detail::build_program("skeleton.vert", "skeleton.frag", {});
    if (!p) return make_error("AnatomyRenderer::create: ", p.error().message);
    r.skeleton = std::move(*p);
    r.skeleton_X_KD = glGetUniformLocation(r.skeleton.get(), "u_X_KD");
    r.skeleton_projection = glGetUniformLocation(r.skeleton.get(), "u_projection");
    r.skeleton_point_size = glGetUniformLocation(r.skeleton.get(), "u_point_size");
    r.skeleton_points = glGetUniformLocation(r.skeleton.get(), "u_points");
  }
  glUseProgram(r.anatomy.program.get());
  glUniform1i(r.anatomy_colour_sampler, 2);
  glUseProgram(0);
  {  // identity pose until set_pose
    for (int j = 0; j < core::kJointCount; ++j) {
      Eigen::Map<Eigen::Matrix4f>(r.X_DA.data() + 16 * j) = Eigen::Matrix4f::Identity();
      r.dq_real[4 * j + 3] = 1.0f;
    }
  }

  // Targets
  if (Status s = make_target(r.layer_colour, r.layer_depth, GL_TEXTURE_2D_ARRAY, width, height, kRegionCount); !s) {
    return s.error();
  }
  if (Status s = make_target(r.combined_colour, r.combined_depth, GL_TEXTURE_2D, width, height, 1); !s) {
    return s.error();
  }
  for (int i = 0; i < kRegionCount; ++i) {
    r.layer_fbo[i] = detail::make_framebuffer();
    glBindFramebuffer(GL_FRAMEBUFFER, r.layer_fbo[i].get());
    glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, r.layer_colour.get(), 0, i);
    glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, r.layer_depth.get(), 0, i);
    if (Status s = check_framebuffer("region layer"); !s) return s.error();
    r.layer_drawn[i] = {0, 0, width, height};  // the new texture's content is undefined: clear it all
  }
  r.combined_fbo = detail::make_framebuffer();
  glBindFramebuffer(GL_FRAMEBUFFER, r.combined_fbo.get());
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, r.combined_colour.get(), 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, r.combined_depth.get(), 0);
  if (Status s = check_framebuffer("combined"); !s) return s.error();
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  // The draw passes read skinned positions and normals, and the structure index from the
  // bind-pose vertices.
  r.skinned_vbo = detail::make_buffer();
  glBindBuffer(GL_ARRAY_BUFFER, r.skinned_vbo.get());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(std::max<std::size_t>(vertices.size(), 1) * sizeof(SkinnedVertex)),
               nullptr, GL_DYNAMIC_COPY);
  r.skinned_capacity = vertices.size();
  r.skinned_vao = detail::make_vertex_array();
  glBindVertexArray(r.skinned_vao.get());
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, sizeof(SkinnedVertex), reinterpret_cast<const void*>(offsetof(SkinnedVertex, p_D)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(SkinnedVertex), reinterpret_cast<const void*>(offsetof(SkinnedVertex, n_D)));
  glBindBuffer(GL_ARRAY_BUFFER, r.vbo.get());
  glEnableVertexAttribArray(4);
  glVertexAttribIPointer(4, 1, GL_UNSIGNED_INT, stride, reinterpret_cast<const void*>(offsetof(GpuVertex, structure)));
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r.ibo.get());
  glBindVertexArray(0);
  glBindBuffer(GL_ARRAY_BUFFER, 0);

  r.skeleton_vao = detail::make_vertex_array();
  r.skeleton_vbo = detail::make_buffer();
  glBindVertexArray(r.skeleton_vao.get());
  glBindBuffer(GL_ARRAY_BUFFER, r.skeleton_vbo.get());
  glBufferData(GL_ARRAY_BUFFER, (core::kJointCount + 2 * core::kBoneCount) * 7 * sizeof(float), nullptr,
               GL_DYNAMIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 7 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, 7 * sizeof(float), reinterpret_cast<const void*>(3 * sizeof(float)));
  glBindVertexArray(0);
  glBindBuffer(GL_ARRAY_BUFFER, 0);

  if (const std::string e = detail::gl_errors(); !e.empty()) {
    return make_error("AnatomyRenderer::create: GL error while uploading: ", e);
  }
  return AnatomyRenderer(std::move(impl));
}

void AnatomyRenderer::set_pose(const std::array<Eigen::Isometry3d, core::kJointCount>& X_DA) {
  if (!impl_) return;
  Impl& r = *impl_;
  for (int j = 0; j < core::kJointCount; ++j) {
    Eigen::Map<Eigen::Matrix4f>(r.X_DA.data() + 16 * j) = X_DA[j].matrix().cast<float>();
    const core::DualQuaternion dq = core::DualQuaternion::from_isometry(X_DA[j]);
    for (int c = 0; c < 4; ++c) {  // Eigen coeffs() order is (x, y, z, w), as the shader's vec4
      r.dq_real[4 * j + c] = static_cast<float>(dq.real.coeffs()[c]);
      r.dq_dual[4 * j + c] = static_cast<float>(dq.dual.coeffs()[c]);
    }
  }
  ++r.pose_version;
}

Status AnatomyRenderer::render(const RenderSettings& settings) {
  if (!impl_) return make_error("AnatomyRenderer::render: moved-from renderer");
  Impl& r = *impl_;
  if (Status s = settings.validate(); !s) return s;
  if (settings.camera.width != r.width || settings.camera.height != r.height) {
    return make_error("AnatomyRenderer::render: camera is ", settings.camera.width, " x ", settings.camera.height,
                      " px, the renderer ", r.width, " x ", r.height, " (use scale_camera)");
  }
  if (!settings.structure_colours.empty() && settings.structure_colours.size() != r.structures.size()) {
    return make_error("AnatomyRenderer::render: structure_colours has ", settings.structure_colours.size(),
                      " entries, the model ", r.structures.size(), " structures");
  }
  r.update_colours(settings);
  r.set_camera(settings);
  r.last = settings;

  if (!settings.reuse_skinning || !r.rendered || r.skinned_pose_version != r.pose_version ||
      r.skinned_method != settings.skinning) {
    r.skin_into(r.skinned_vbo, r.skinned_capacity, settings.skinning);
    r.skinned_pose_version = r.pose_version;
    r.skinned_method = settings.skinning;
    r.secondary_valid = false;
  }

  r.set_raster_state(settings);
  r.use_skin_program(r.anatomy, settings.skinning);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_BUFFER, r.colour_texture.get());
  glBindVertexArray(r.skinned_vao.get());
  const float clear_colour[4] = {0, 0, 0, 0};
  const float clear_depth = 1.0f;
  if (settings.draw_layers) r.draw_layers(r.layer_fbo, r.layer_drawn, settings, r.width, r.height);
  // The combined image draws the (already skinned) geometry again, all regions depth-tested
  // together: on llvmpipe this measured ~4x cheaper than a full-screen depth merge of the layers.
  if (settings.draw_combined) {
    glBindFramebuffer(GL_FRAMEBUFFER, r.combined_fbo.get());
    glClearBufferfv(GL_COLOR, 0, clear_colour);
    glClearBufferfv(GL_DEPTH, 0, &clear_depth);
    r.draw_regions(0, kRegionCount, settings, true);
  }
  glBindVertexArray(0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  r.rendered = true;
  r.layers_valid = settings.draw_layers;
  r.combined_valid = settings.draw_combined;
  if (const std::string e = detail::gl_errors(); !e.empty()) return make_error("AnatomyRenderer::render: ", e);
  return {};
}

Status AnatomyRenderer::draw_skeleton(const core::JointPositions& p_D, const SkeletonStyle& style) {
  if (!impl_) return make_error("AnatomyRenderer::draw_skeleton: moved-from renderer");
  Impl& r = *impl_;
  if (!r.combined_valid) {
    return make_error("AnatomyRenderer::draw_skeleton: no combined image (call render() with draw_combined first)");
  }
  if (!(style.joint_px > 0) || !(style.bone_px > 0)) {
    return make_error("AnatomyRenderer::draw_skeleton: joint_px = ", style.joint_px, ", bone_px = ", style.bone_px,
                      ". Violated constraint: both > 0");
  }
  std::vector<float> data;
  data.reserve((core::kJointCount + 2 * core::kBoneCount) * 7);
  auto push = [&data](const Eigen::Vector3d& p, const Rgba& c) {
    for (int k = 0; k < 3; ++k) data.push_back(static_cast<float>(p[k]));
    for (int k = 0; k < 4; ++k) data.push_back(c[k]);
  };
  for (const core::Bone& b : core::bones()) {
    push(p_D[core::index(b.parent)], style.bone_colour);
    push(p_D[core::index(b.child)], style.bone_colour);
  }
  for (int j = 0; j < core::kJointCount; ++j) push(p_D[j], style.joint_colour);

  glBindFramebuffer(GL_FRAMEBUFFER, r.combined_fbo.get());
  glViewport(0, 0, r.width, r.height);
  glDisable(GL_CULL_FACE);
  if (style.depth_test) {
    glEnable(GL_DEPTH_TEST);
  } else {
    glDisable(GL_DEPTH_TEST);
  }
  glDepthMask(GL_FALSE);
  glEnable(GL_BLEND);
  glBlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  glEnable(GL_PROGRAM_POINT_SIZE);
  glUseProgram(r.skeleton.get());
  glUniformMatrix4fv(r.skeleton_X_KD, 1, GL_FALSE, r.X_KD.data());
  glUniformMatrix4fv(r.skeleton_projection, 1, GL_FALSE, r.projection.data());
  glUniform1f(r.skeleton_point_size, style.joint_px);
  glBindVertexArray(r.skeleton_vao.get());
  glBindBuffer(GL_ARRAY_BUFFER, r.skeleton_vbo.get());
  glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(data.size() * sizeof(float)), data.data());
  glUniform1i(r.skeleton_points, 0);
  GLfloat range[2] = {1.0f, 1.0f};
  glGetFloatv(GL_ALIASED_LINE_WIDTH_RANGE, range);
  glLineWidth(std::clamp(style.bone_px, range[0], range[1]));
  glDrawArrays(GL_LINES, 0, 2 * core::kBoneCount);
  glUniform1i(r.skeleton_points, 1);
  glDrawArrays(GL_POINTS, 2 * core::kBoneCount, core::kJointCount);
  glLineWidth(1.0f);
  glDisable(GL_PROGRAM_POINT_SIZE);
  glDisable(GL_BLEND);
  glDepthMask(GL_TRUE);
  glEnable(GL_DEPTH_TEST);
  glBindVertexArray(0);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (const std::string e = detail::gl_errors(); !e.empty()) return make_error("AnatomyRenderer::draw_skeleton: ", e);
  return {};
}

Status AnatomyRenderer::read_combined(ImageRGBA8& colour, DepthImage* depth) {
  if (!impl_) return make_error("AnatomyRenderer::read_combined: moved-from renderer");
  if (!impl_->combined_valid) {
    return make_error("AnatomyRenderer::read_combined: the last render() drew no combined image");
  }
  return impl_->read(impl_->combined_fbo.get(), colour, depth);
}

Status AnatomyRenderer::create_secondary_layers(int width, int height) {
  if (!impl_) return make_error("AnatomyRenderer::create_secondary_layers: moved-from renderer");
  Impl& r = *impl_;
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  if (width <= 0 || height <= 0 || width > max_size || height > max_size) {
    return make_error("AnatomyRenderer::create_secondary_layers: size ", width, " x ", height,
                      ". Violated constraint: 0 < size <= ", max_size);
  }
  if (Status s = make_target(r.secondary_colour, r.secondary_depth, GL_TEXTURE_2D_ARRAY, width, height, kRegionCount); !s) {
    return s;
  }
  for (int i = 0; i < kRegionCount; ++i) {
    r.secondary_fbo[i] = detail::make_framebuffer();
    glBindFramebuffer(GL_FRAMEBUFFER, r.secondary_fbo[i].get());
    glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, r.secondary_colour.get(), 0, i);
    glFramebufferTextureLayer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, r.secondary_depth.get(), 0, i);
    if (Status s = check_framebuffer("secondary region layer"); !s) {
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      return s;
    }
    r.secondary_drawn[i] = {0, 0, width, height};
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  r.secondary_width = width;
  r.secondary_height = height;
  r.secondary_valid = false;
  return {};
}

Status AnatomyRenderer::render_secondary_layers(const RenderSettings& settings) {
  if (!impl_) return make_error("AnatomyRenderer::render_secondary_layers: moved-from renderer");
  Impl& r = *impl_;
  if (r.secondary_width == 0) return make_error("AnatomyRenderer::render_secondary_layers: no secondary layers (create_secondary_layers)");
  if (!r.rendered || r.skinned_pose_version != r.pose_version) {
    return make_error("AnatomyRenderer::render_secondary_layers: no render() for the current pose to reuse");
  }
  if (Status s = settings.validate(); !s) return s;
  if (settings.camera.width != r.secondary_width || settings.camera.height != r.secondary_height) {
    return make_error("AnatomyRenderer::render_secondary_layers: camera is ", settings.camera.width, " x ",
                      settings.camera.height, " px, the secondary layers ", r.secondary_width, " x ", r.secondary_height);
  }
  if (!settings.structure_colours.empty() && settings.structure_colours.size() != r.structures.size()) {
    return make_error("AnatomyRenderer::render_secondary_layers: structure_colours has ", settings.structure_colours.size(),
                      " entries, the model ", r.structures.size(), " structures");
  }
  r.update_colours(settings);
  r.set_camera(settings, r.secondary_width, r.secondary_height);
  r.set_raster_state(settings, r.secondary_width, r.secondary_height);
  r.use_skin_program(r.anatomy, settings.skinning);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_BUFFER, r.colour_texture.get());
  glBindVertexArray(r.skinned_vao.get());
  r.draw_layers(r.secondary_fbo, r.secondary_drawn, settings, r.secondary_width, r.secondary_height);
  glBindVertexArray(0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  // Back to the primary camera (pick and draw_skeleton use it), and the primary's colours.
  r.set_camera(r.last);
  r.update_colours(r.last);
  r.secondary_valid = true;
  r.secondary_last = settings;
  if (const std::string e = detail::gl_errors(); !e.empty()) return make_error("AnatomyRenderer::render_secondary_layers: ", e);
  return {};
}

Status AnatomyRenderer::read_secondary_layer(anatomy::Region region, ImageRGBA8& colour, DepthImage* depth) {
  if (!impl_) return make_error("AnatomyRenderer::read_secondary_layer: moved-from renderer");
  const int i = static_cast<int>(region);
  if (i < 0 || i >= kRegionCount) {
    return make_error("AnatomyRenderer::read_secondary_layer: region ", i, ". Violated constraint: 0 <= region < ", kRegionCount);
  }
  Impl& r = *impl_;
  if (!r.secondary_valid) return make_error("AnatomyRenderer::read_secondary_layer: no render_secondary_layers() since the last render()");
  // read() converts window depth with the near/far of `last`: the secondary's own for this call.
  const RenderSettings keep = r.last;
  r.last = r.secondary_last;
  Status s = r.read(r.secondary_fbo[i].get(), colour, depth, r.secondary_width, r.secondary_height);
  r.last = keep;
  return s;
}

unsigned AnatomyRenderer::layer_depth_texture() const {
  return impl_ && impl_->layers_valid ? impl_->layer_depth.get() : 0u;
}

unsigned AnatomyRenderer::layer_texture() const {
  return impl_ && impl_->layers_valid ? impl_->layer_colour.get() : 0u;
}

Status AnatomyRenderer::read_layer(anatomy::Region region, ImageRGBA8& colour, DepthImage* depth) {
  if (!impl_) return make_error("AnatomyRenderer::read_layer: moved-from renderer");
  const int i = static_cast<int>(region);
  if (i < 0 || i >= kRegionCount) {
    return make_error("AnatomyRenderer::read_layer: region ", i, ". Violated constraint: 0 <= region < ", kRegionCount);
  }
  if (!impl_->layers_valid) return make_error("AnatomyRenderer::read_layer: the last render() drew no layers");
  return impl_->read(impl_->layer_fbo[i].get(), colour, depth);
}

int AnatomyRenderer::pick(int u, int v) {
  if (!impl_) return -1;
  Impl& r = *impl_;
  if (!r.rendered || u < 0 || v < 0 || u >= r.width || v >= r.height) return -1;
  if (r.pick_fbo.get() == 0) {
    r.pick_id = detail::make_renderbuffer();
    r.pick_depth = detail::make_renderbuffer();
    glBindRenderbuffer(GL_RENDERBUFFER, r.pick_id.get());
    glRenderbufferStorage(GL_RENDERBUFFER, GL_R32I, r.width, r.height);
    glBindRenderbuffer(GL_RENDERBUFFER, r.pick_depth.get());
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, r.width, r.height);
    glBindRenderbuffer(GL_RENDERBUFFER, 0);
    r.pick_fbo = detail::make_framebuffer();
    glBindFramebuffer(GL_FRAMEBUFFER, r.pick_fbo.get());
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, r.pick_id.get());
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, r.pick_depth.get());
    if (!check_framebuffer("pick")) {
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      r.pick_fbo.reset();
      return -1;
    }
  }
  glBindFramebuffer(GL_FRAMEBUFFER, r.pick_fbo.get());
  r.set_raster_state(r.last);
  // Only the picked pixel is rasterised; window y is the image row v (see set_camera).
  glEnable(GL_SCISSOR_TEST);
  glScissor(u, v, 1, 1);
  const GLint none[4] = {-1, -1, -1, -1};
  const float clear_depth = 1.0f;
  glClearBufferiv(GL_COLOR, 0, none);
  glClearBufferfv(GL_DEPTH, 0, &clear_depth);
  r.use_skin_program(r.pick, r.last.skinning);
  glBindVertexArray(r.skinned_vao.get());  // skinned by the last render()
  r.draw_regions(0, kRegionCount, r.last, false);
  GLint id = -1;
  glBindFramebuffer(GL_READ_FRAMEBUFFER, r.pick_fbo.get());
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(u, v, 1, 1, GL_RED_INTEGER, GL_INT, &id);
  glDisable(GL_SCISSOR_TEST);
  glBindVertexArray(0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (!detail::gl_errors().empty()) return -1;
  return id >= 0 && id < structure_count() ? id : -1;
}

Status AnatomyRenderer::skinned_positions(anatomy::Skinning method, std::vector<Eigen::Vector3f>& p_D) {
  if (!impl_) return make_error("AnatomyRenderer::skinned_positions: moved-from renderer");
  Impl& r = *impl_;
  const std::size_t n = vertex_count();
  p_D.resize(n);
  if (n == 0) return {};
  r.skin_into(r.feedback_buffer, r.feedback_capacity, method);
  std::vector<SkinnedVertex> skinned(n);
  glBindBuffer(GL_ARRAY_BUFFER, r.feedback_buffer.get());
  glGetBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(n * sizeof(SkinnedVertex)), skinned.data());
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  for (std::size_t i = 0; i < n; ++i) p_D[i] = Eigen::Vector3f(skinned[i].p_D[0], skinned[i].p_D[1], skinned[i].p_D[2]);
  if (const std::string e = detail::gl_errors(); !e.empty()) {
    return make_error("AnatomyRenderer::skinned_positions: ", e);
  }
  return {};
}

std::size_t AnatomyRenderer::vertex_offset(int structure) const {
  if (!impl_ || structure < 0) return 0;
  const auto& o = impl_->vertex_offsets;
  return o[std::min<std::size_t>(static_cast<std::size_t>(structure), o.size() - 1)];
}

std::size_t AnatomyRenderer::vertex_count() const { return impl_ ? impl_->vertex_offsets.back() : 0; }

Status AnatomyRenderer::blit_to_window(int window_width, int window_height) {
  if (!impl_) return make_error("AnatomyRenderer::blit_to_window: moved-from renderer");
  if (window_width <= 0 || window_height <= 0) {
    return make_error("AnatomyRenderer::blit_to_window: size ", window_width, " x ", window_height,
                      ". Violated constraint: both > 0");
  }
  Impl& r = *impl_;
  glBindFramebuffer(GL_READ_FRAMEBUFFER, r.combined_fbo.get());
  glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
  const float black[4] = {0, 0, 0, 1};
  glClearBufferfv(GL_COLOR, 0, black);
  // Image row 0 is stored at window y = 0 (the bottom): flip to show it at the top.
  glBlitFramebuffer(0, 0, r.width, r.height, 0, window_height, window_width, 0, GL_COLOR_BUFFER_BIT, GL_LINEAR);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (const std::string e = detail::gl_errors(); !e.empty()) return make_error("AnatomyRenderer::blit_to_window: ", e);
  return {};
}

void AnatomyRenderer::finish() { glFinish(); }

int AnatomyRenderer::width() const { return impl_ ? impl_->width : 0; }
int AnatomyRenderer::height() const { return impl_ ? impl_->height : 0; }
int AnatomyRenderer::structure_count() const { return impl_ ? static_cast<int>(impl_->structures.size()) : 0; }

}  // namespace anatomirror::render
