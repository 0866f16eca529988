#pragma once
/// \file
/// GPU rendering of the skinned anatomy (paper §2.3 and §4): the model's structures are
/// skinned to the tracked pose in the vertex shader (linear blend or dual-quaternion skinning,
/// Kavan 2008), projected with the Kinect colour camera's exact intrinsics, and drawn into
/// one RGBA + depth layer per anatomy region (the five regions the image-space correction of
/// §5 works on) and into a combined image of all regions, depth-tested together.
///
/// Image convention: row 0 is the image top and pixel (u, v) has its centre at the continuous
/// coordinate (u, v) that core::CameraModel::project returns, so a point projects into pixel
/// (round(u), round(v)). Colours are premultiplied RGBA (render/image.hpp).
///
/// Per render(): one transform-feedback pass skins every vertex (position and normal) into a
/// GPU buffer; the five layer passes and the combined pass then draw that buffer with a cheap
/// projection-only vertex shader, so skinning costs one pass however many targets are drawn.
/// (Building the combined image by a full-screen depth merge of the layers measured ~4x slower
/// than drawing the skinned geometry once more on llvmpipe.)
///
/// Needs a current GL ≥ 3.3 core context (render/gl_context.hpp) for its whole life: create,
/// draw, read back and destroy it with the same context current.

#include <array>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "anatomirror/anatomy/model.hpp"
#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/render/image.hpp"

namespace anatomirror::render {

/// Straight (not premultiplied) RGBA in [0, 1].
using Rgba = std::array<float, 4>;

/// Default material colours, indexed by anatomy::System.
inline constexpr std::array<Rgba, anatomy::kSystemCount> kDefaultColours{{
    {0.93f, 0.80f, 0.66f, 0.35f},  // skin: translucent beige
    {0.93f, 0.90f, 0.78f, 1.0f},   // bone: ivory
    {0.72f, 0.16f, 0.14f, 1.0f},   // muscle: red
    {0.80f, 0.42f, 0.42f, 1.0f},   // organ: pink; each organ varies toward brown
}};

struct RenderSettings {
  anatomy::Skinning skinning = anatomy::Skinning::DualQuaternion;
  /// Which systems to draw, indexed by anatomy::System (skin, bone, muscle, organ).
  std::array<bool, anatomy::kSystemCount> systems{false, true, true, true};
  /// Material colour per system (straight RGBA, [0, 1]); alpha < 1 draws the system
  /// translucently, after the opaque ones.
  std::array<Rgba, anatomy::kSystemCount> colours = kDefaultColours;
  /// Per-structure variation in [0, 1]: organs shift toward brown, muscles and bones vary in
  /// brightness, by up to this fraction (a stable hash of the structure index), so neighbours
  /// stay distinguishable.
  float variation = 0.35f;
  /// Optional colour per structure (straight RGBA, one per model structure, in model order):
  /// when given it replaces the system colours and the variation (translucency is still
  /// decided by the system colour's alpha). Empty: colour by system.
  std::vector<Rgba> structure_colours;
  /// The camera the image is rendered for; its width and height must equal the renderer's
  /// (use scale_camera for other sizes). Points are given in its depth frame D.
  core::CameraModel camera = core::kinect_v2_color();
  double near_m = 0.1;  ///< near clipping distance along the camera axis, m (> 0)
  double far_m = 10.0;  ///< far clipping distance, m (> near_m)
  /// true: the image as the Kinect delivers it (already a mirror view, u grows with +x);
  /// false: flipped left–right to the true camera view (flip the colour frame to match with
  /// render::flip_horizontal before compositing).
  bool mirror = true;
  /// Skip triangles facing away from the camera (meshes wound counter-clockwise seen from
  /// outside, as Mesh::compute_normals assumes). Saves raster work on closed meshes.
  bool cull_back_faces = true;
  /// Which targets render() draws (skipping one saves its clear and raster work): the five
  /// region layers (what the per-region correction of §5 needs) and the combined image.
  bool draw_layers = true;
  bool draw_combined = true;
  /// Skip skinning when the vertices were already skinned for the current pose (by an earlier
  /// render() since set_pose): a second render() of the same pose draws only.
  bool reuse_skinning = false;

  /// Fails (naming the field and value) on near/far, variation or colours out of range.
  Status validate() const;
};

/// How draw_skeleton draws: joints as discs, bones as lines, straight RGBA colours.
struct SkeletonStyle {
  float joint_px = 9.0f;  ///< joint disc diameter, px (> 0)
  float bone_px = 3.0f;   ///< bone line width, px (> 0; contexts may clamp it to 1)
  Rgba joint_colour{0.2f, 0.9f, 0.3f, 1.0f};
  Rgba bone_colour{1.0f, 0.85f, 0.2f, 1.0f};
  /// false: drawn on top (the skeleton lies inside the body); true: hidden by the anatomy.
  bool depth_test = false;
};

/// The camera with its intrinsics rescaled to a `width` × `height` image (> 0), keeping the
/// pixel-centre convention (u' + ½ = s·(u + ½)).
core::CameraModel scale_camera(const core::CameraModel& camera, int width, int height);

/// The skinned anatomy renderer. Move-only; holds GL objects of the context current at create.
class AnatomyRenderer {
 public:
  /// Uploads every structure of `model` once: one vertex and index buffer, structures grouped
  /// by region and system into draw ranges, with per-vertex joints, weights and structure index.
  /// `width` × `height`: the image size in px (> 0, at most GL_MAX_TEXTURE_SIZE). Fails without
  /// a current context, on a bad size, on a model whose meshes or weights are invalid (a joint
  /// index ≥ 25, weights missing), or when a shader does not compile (with the GL log).
  static Result<AnatomyRenderer> create(const anatomy::AnatomyModel& model, int width, int height);

  AnatomyRenderer(AnatomyRenderer&&) noexcept;
  AnatomyRenderer& operator=(AnatomyRenderer&&) noexcept;
  ~AnatomyRenderer();

  /// Sets the 25 segment skinning transforms X_DA,j (bind space A → camera space D, m), e.g.
  /// from anatomy::skinning_transforms. Uploaded as matrices and as dual quaternions.
  void set_pose(const std::array<Eigen::Isometry3d, core::kJointCount>& X_DA);

  /// Draws all five region layers and the combined image for the current pose. Fails on
  /// invalid settings (validate(), or a camera whose size differs from the renderer's) or a GL
  /// error.
  Status render(const RenderSettings& settings);

  /// Draws the tracked skeleton into the combined image of the last render() (call it after
  /// render() and before read_combined). `p_D`: the 25 joint positions, m, camera space D.
  /// Fails before any render() or on a non-positive size in `style`.
  Status draw_skeleton(const core::JointPositions& p_D, const SkeletonStyle& style = {});

  /// Reads the combined image (and, if `depth` is given, its metric depth) into caller-owned
  /// images, resized to width() × height() (storage reused when the size matches). Fails when
  /// the last render() did not draw it (draw_combined = false, or none yet).
  Status read_combined(ImageRGBA8& colour, DepthImage* depth = nullptr);
  /// Reads one region's layer likewise (fails when the last render() drew no layers).
  Status read_layer(anatomy::Region region, ImageRGBA8& colour, DepthImage* depth = nullptr);

  /// Index (into model.structures) of the structure seen at pixel (u, v) of the last render(),
  /// or -1 for background, a pixel outside the image, or before any render(). Renders an
  /// integer id buffer of that one pixel on demand (scissored), so render() pays nothing for it.
  int pick(int u, int v);

  /// Skinned positions of every vertex (m, frame D) for the current pose by `method`, read back
  /// with transform feedback (the oracle tests compare with anatomy::skin_structure).
  /// `p_D` gets vertex_count() entries; structure s owns [vertex_offset(s), vertex_offset(s+1)).
  Status skinned_positions(anatomy::Skinning method, std::vector<Eigen::Vector3f>& p_D);
  std::size_t vertex_offset(int structure) const;
  std::size_t vertex_count() const;

  /// Copies the combined image to the default framebuffer (a GlContext window) scaled to
  /// `window_width` × `window_height` px, the right way up. Call the window's swap afterwards.
  Status blit_to_window(int window_width, int window_height);

  /// A second set of five region layers of another size (e.g. the depth camera's 512 × 424
  /// grid, for the image-space correction), drawn by render_secondary_layers from the vertices
  /// the last render() skinned: skinning (the larger part of a frame's vertex work on
  /// llvmpipe, which does it on one thread) is not repeated. Fails on a bad size.
  Status create_secondary_layers(int width, int height);
  /// Draws the secondary layers for `settings` (its camera the secondary size) after a
  /// render() of the current pose. Fails without create_secondary_layers, without a render()
  /// since the last set_pose, or on invalid settings.
  Status render_secondary_layers(const RenderSettings& settings);
  /// Reads one secondary layer (as read_layer).
  Status read_secondary_layer(anatomy::Region region, ImageRGBA8& colour, DepthImage* depth = nullptr);

  /// The GL name of the region layers' colour texture (a 2D array texture, one layer per
  /// region, premultiplied RGBA8, image row v in texture row v), for render::WarpCompositor;
  /// 0 before any render() that drew layers.
  unsigned layer_texture() const;
  /// Likewise their depth texture (DEPTH_COMPONENT32F window depth of the render's projection).
  unsigned layer_depth_texture() const;

  /// Blocks until the GL has finished all submitted work (glFinish), for timing stages.
  void finish();

  int width() const;
  int height() const;
  int structure_count() const;

  struct Impl;

 private:
  explicit AnatomyRenderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace anatomirror::render
