/// \file
/// GPU cage warping and occlusion layering of the region layers (render/warp_compositor.hpp).

#include "anatomirror/render/warp_compositor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "gl_util.hpp"

namespace anatomirror::render {

namespace {
void delete_sampler(GLuint id) { glDeleteSamplers(1, &id); }
using Sampler = detail::GlName<delete_sampler>;
constexpr float kFar = 20.0f;  // m: synthetic depths are stored as z / kFar
constexpr int kMaxLinks = 8;
}  // namespace

struct WarpCompositor::Impl {
  int width = 0, height = 0;
  detail::Program program;
  detail::Texture colour, depth;
  detail::Framebuffer fbo;
  detail::VertexArray vao;
  detail::Buffer vbo, ibo;
  Sampler sampler;
  GLint u_layer_depths = -1, u_occlusion = -1;
  GLint u_size = -1, u_layers = -1, u_layer = -1, u_link_count = -1, u_links = -1, u_z = -1, u_radius = -1,
        u_focal = -1, u_far = -1;
  std::vector<float> vertices;        // (dst.x, dst.y, src.x, src.y) per vertex, reused
  std::vector<std::uint32_t> indices; // reused
  DrawnBox last_box;
};

DrawnBox drawn_box(const std::vector<float>& vertices, int width, int height) {
  // A pixel u is covered only where a triangle contains its centre, so only pixels within the
  // vertices' bounds [min, max] (px, centres at integers) can be; one pixel more either side.
  float x0 = std::numeric_limits<float>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (std::size_t i = 0; i + 3 < vertices.size(); i += 4) {
    const float x = vertices[i], y = vertices[i + 1];
    if (!std::isfinite(x) || !std::isfinite(y)) return {0, 0, width, height};
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  }
  if (!(x1 >= x0) || !(y1 >= y0)) return {};
  auto clamp = [](float v, int hi) { return static_cast<int>(std::clamp(v, 0.0f, static_cast<float>(hi))); };
  DrawnBox b{clamp(std::floor(x0) - 1.0f, width), clamp(std::floor(y0) - 1.0f, height),
             clamp(std::ceil(x1) + 2.0f, width), clamp(std::ceil(y1) + 2.0f, height)};
  if (b.empty()) return {};
  return b;
}

DrawnBox WarpCompositor::last_box() const { return impl_ ? impl_->last_box : DrawnBox{}; }

WarpCompositor::WarpCompositor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
WarpCompositor::WarpCompositor(WarpCompositor&&) noexcept = default;
WarpCompositor& WarpCompositor::operator=(WarpCompositor&&) noexcept = default;
WarpCompositor::~WarpCompositor() = default;

Result<WarpCompositor> WarpCompositor::create(int width, int height) {
  if (width <= 0 || height <= 0) {
    return make_error("WarpCompositor::create: size ", width, " x ", height, ". Violated constraint: > 0");
  }
  auto impl = std::make_unique<Impl>();
  Impl& c = *impl;
  c.width = width;
  c.height = height;
  auto p = detail::build_program("warp.vert", "warp.frag", {});
  if (!p) return p.error();
  c.program = std::move(*p);
  const GLuint prog = c.program.get();
  c.u_size = glGetUniformLocation(prog, "u_size");
  c.u_layers = glGetUniformLocation(prog, "u_layers");
  c.u_layer_depths = glGetUniformLocation(prog, "u_layer_depths");
  c.u_occlusion = glGetUniformLocation(prog, "u_occlusion");
  c.u_layer = glGetUniformLocation(prog, "u_layer");
  c.u_link_count = glGetUniformLocation(prog, "u_link_count");
  c.u_links = glGetUniformLocation(prog, "u_links");
  c.u_z = glGetUniformLocation(prog, "u_z");
  c.u_radius = glGetUniformLocation(prog, "u_radius");
  c.u_focal = glGetUniformLocation(prog, "u_focal");
  c.u_far = glGetUniformLocation(prog, "u_far");

  c.colour = detail::make_texture();
  glBindTexture(GL_TEXTURE_2D, c.colour.get());
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, width, height, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  c.depth = detail::make_texture();
  glBindTexture(GL_TEXTURE_2D, c.depth.get());
  glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT32F, width, height, 0, GL_DEPTH_COMPONENT, GL_FLOAT, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glBindTexture(GL_TEXTURE_2D, 0);
  c.fbo = detail::make_framebuffer();
  glBindFramebuffer(GL_FRAMEBUFFER, c.fbo.get());
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, c.colour.get(), 0);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, c.depth.get(), 0);
  const GLenum fb = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (fb != GL_FRAMEBUFFER_COMPLETE) return make_error("WarpCompositor::create: framebuffer incomplete (", fb, ")");

  // Bilinear sampling of the layers without touching the renderer's (nearest) texture state.
  GLuint s = 0;
  glGenSamplers(1, &s);
  c.sampler = Sampler(s);
  glSamplerParameteri(s, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glSamplerParameteri(s, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glSamplerParameteri(s, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glSamplerParameteri(s, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);

  c.vao = detail::make_vertex_array();
  c.vbo = detail::make_buffer();
  c.ibo = detail::make_buffer();
  glBindVertexArray(c.vao.get());
  glBindBuffer(GL_ARRAY_BUFFER, c.vbo.get());
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), reinterpret_cast<void*>(2 * sizeof(float)));
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, c.ibo.get());
  glBindVertexArray(0);
  glBindBuffer(GL_ARRAY_BUFFER, 0);
  if (const std::string e = detail::gl_errors(); !e.empty()) return make_error("WarpCompositor::create: ", e);
  return WarpCompositor(std::move(impl));
}

Status WarpCompositor::compose(const AnatomyRenderer& renderer,
                               const std::array<RegionWarp, anatomy::kRegionCount>& regions, float focal_px,
                               ImageRGBA8& out, Occlusion occlusion) {
  if (!impl_) return make_error("WarpCompositor::compose: moved-from compositor");
  Impl& c = *impl_;
  if (renderer.width() != c.width || renderer.height() != c.height) {
    return make_error("WarpCompositor::compose: renderer is ", renderer.width(), " x ", renderer.height(),
                      " px, the compositor ", c.width, " x ", c.height);
  }
  const GLuint layers = renderer.layer_texture();
  if (layers == 0) return make_error("WarpCompositor::compose: the renderer's last render() drew no layers");
  if (!(focal_px > 0)) return make_error("WarpCompositor::compose: focal length ", focal_px, " px. Violated constraint: > 0");

  // One vertex and index buffer for all five regions: warped cages, or an identity quad.
  c.vertices.clear();
  c.indices.clear();
  std::array<std::pair<std::size_t, std::size_t>, anatomy::kRegionCount> range{};  // first index, count
  const float W = static_cast<float>(c.width), H = static_cast<float>(c.height);
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    const RegionWarp& g = regions[r];
    if (g.links.size() > static_cast<std::size_t>(kMaxLinks) || g.z_m.size() != g.links.size() ||
        g.radius_m.size() != g.links.size()) {
      return make_error("WarpCompositor::compose: region ", r, " has ", g.links.size(), " links, ", g.z_m.size(),
                        " depths and ", g.radius_m.size(), " radii. Violated constraint: equal, at most ", kMaxLinks);
    }
    const std::uint32_t base = static_cast<std::uint32_t>(c.vertices.size() / 4);
    range[r].first = c.indices.size();
    if (g.warp) {
      if (g.src.size() != g.dst.size()) {
        return make_error("WarpCompositor::compose: region ", r, " cage has ", g.src.size(), " source and ",
                          g.dst.size(), " target vertices");
      }
      for (std::size_t v = 0; v < g.src.size(); ++v) {
        c.vertices.insert(c.vertices.end(), {g.dst[v].x(), g.dst[v].y(), g.src[v].x(), g.src[v].y()});
      }
      for (const auto& t : g.triangles) {
        for (std::uint32_t k : t) {
          if (k >= g.src.size()) {
            return make_error("WarpCompositor::compose: region ", r, " triangle index ", k, " past its ",
                              g.src.size(), " vertices");
          }
          c.indices.push_back(base + k);
        }
      }
    } else {
      // Corners at the outer pixel edges: centres (−½, −½) … (W − ½, H − ½).
      const float x0 = -0.5f, y0 = -0.5f, x1 = W - 0.5f, y1 = H - 0.5f;
      c.vertices.insert(c.vertices.end(), {x0, y0, x0, y0, x1, y0, x1, y0, x1, y1, x1, y1, x0, y1, x0, y1});
      c.indices.insert(c.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
    }
    range[r].second = c.indices.size() - range[r].first;
  }

  const DrawnBox box = drawn_box(c.vertices, c.width, c.height);
  c.last_box = box;
  out.resize(c.width, c.height);
  if (box.empty()) {  // nothing to draw: the composite is empty
    std::fill(out.rgba.begin(), out.rgba.end(), std::uint8_t{0});
    return {};
  }
  // Everything outside the box stays empty: the clear, the draw and the readback are limited
  // to it (the user covers a fraction of a 1080p frame).
  glBindFramebuffer(GL_FRAMEBUFFER, c.fbo.get());
  glViewport(0, 0, c.width, c.height);
  glEnable(GL_SCISSOR_TEST);
  glScissor(box.x0, box.y0, box.x1 - box.x0, box.y1 - box.y0);
  const float clear_colour[4] = {0, 0, 0, 0};
  const float clear_depth = 1.0f;
  glClearBufferfv(GL_COLOR, 0, clear_colour);
  glClearBufferfv(GL_DEPTH, 0, &clear_depth);
  glDisable(GL_BLEND);
  glDisable(GL_CULL_FACE);  // deformed triangles may flip
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glUseProgram(c.program.get());
  glUniform2f(c.u_size, W, H);
  glUniform1i(c.u_layers, 0);
  glUniform1i(c.u_layer_depths, 1);
  glUniform1i(c.u_occlusion, occlusion == Occlusion::LayerDepth ? 0 : 1);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D_ARRAY, renderer.layer_depth_texture());
  glBindSampler(1, c.sampler.get());
  glUniform1f(c.u_focal, focal_px);
  glUniform1f(c.u_far, kFar);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D_ARRAY, layers);
  glBindSampler(0, c.sampler.get());
  glBindVertexArray(c.vao.get());
  glBindBuffer(GL_ARRAY_BUFFER, c.vbo.get());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(c.vertices.size() * sizeof(float)), c.vertices.data(),
               GL_STREAM_DRAW);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(c.indices.size() * sizeof(std::uint32_t)),
               c.indices.data(), GL_STREAM_DRAW);
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    const RegionWarp& g = regions[r];
    if (range[r].second == 0) continue;
    float links[4 * kMaxLinks] = {}, z[2 * kMaxLinks] = {}, radius[kMaxLinks] = {};
    for (std::size_t i = 0; i < g.links.size(); ++i) {
      radius[i] = g.radius_m[i];
      for (int k = 0; k < 4; ++k) links[4 * i + k] = g.links[i][k];
      z[2 * i] = g.z_m[i].x();
      z[2 * i + 1] = g.z_m[i].y();
    }
    glUniform1i(c.u_layer, r);
    glUniform1i(c.u_link_count, static_cast<GLint>(g.links.size()));
    glUniform4fv(c.u_links, kMaxLinks, links);
    glUniform2fv(c.u_z, kMaxLinks, z);
    glUniform1fv(c.u_radius, kMaxLinks, radius);
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(range[r].second), GL_UNSIGNED_INT,
                   reinterpret_cast<void*>(range[r].first * sizeof(std::uint32_t)));
  }
  glBindVertexArray(0);
  glBindSampler(1, 0);
  glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
  glActiveTexture(GL_TEXTURE0);
  glBindSampler(0, 0);
  glBindTexture(GL_TEXTURE_2D_ARRAY, 0);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_SCISSOR_TEST);

  // The box read straight into its place in `out` (image row v is GL row v); the rest zeroed.
  glBindFramebuffer(GL_READ_FRAMEBUFFER, c.fbo.get());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glPixelStorei(GL_PACK_ROW_LENGTH, c.width);
  glPixelStorei(GL_PACK_SKIP_PIXELS, box.x0);
  glPixelStorei(GL_PACK_SKIP_ROWS, box.y0);
  glReadPixels(box.x0, box.y0, box.x1 - box.x0, box.y1 - box.y0, GL_RGBA, GL_UNSIGNED_BYTE, out.rgba.data());
  glPixelStorei(GL_PACK_ROW_LENGTH, 0);
  glPixelStorei(GL_PACK_SKIP_PIXELS, 0);
  glPixelStorei(GL_PACK_SKIP_ROWS, 0);
  const std::size_t row = static_cast<std::size_t>(c.width) * 4;
  std::uint8_t* data = out.rgba.data();
  std::fill(data, data + box.y0 * row, std::uint8_t{0});
  std::fill(data + box.y1 * row, data + c.height * row, std::uint8_t{0});
  for (int v = box.y0; v < box.y1; ++v) {
    std::uint8_t* line = data + v * row;
    std::fill(line, line + box.x0 * 4, std::uint8_t{0});
    std::fill(line + box.x1 * 4, line + row, std::uint8_t{0});
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (const std::string e = detail::gl_errors(); !e.empty()) return make_error("WarpCompositor::compose: ", e);
  return {};
}

}  // namespace anatomirror::render
