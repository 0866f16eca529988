// The skin: one closed surface of the whole body (paper §2: the skin layer the mirror image is
// registered to), the smooth union of the outer form of soft_body.hpp.
#include "builder.hpp"
#include "soft_body.hpp"

namespace anatomirror::anatomy::detail {

namespace {

/// Blend width of the union of the body's parts (the soft fold where a limb meets the trunk).
constexpr double kBlend = 0.012;  // × stature
/// Voxel size of the skin at Standard detail: 9 mm at 1.75 m keeps it near 12k vertices.
constexpr double kVoxel = 0.0051;  // × stature

}  // namespace

void add_skin(Builder& b) {
  const soft::BodyForm body = soft::body_form(b);
  const double H = body.H;
  std::vector<Shape> parts = {body.trunk, body.neck, body.head, body.face};
  for (int k = 0; k < 2; ++k) {
    parts.push_back(body.arm[k].skin(0.0));
    parts.push_back(body.leg[k].skin(0.0));
  }
  parts.insert(parts.end(), body.extras.begin(), body.extras.end());
  for (int k = 0; k < 2; ++k) {
    parts.push_back(body.shoulder[k]);
    parts.push_back(body.buttock[k]);
  }
  // Builder::voxel takes the thinnest dimension, six voxels across it.
  b.add("skin", System::Skin, Side::None, core::JointId::SpineBase, unite(parts, kBlend * H), 6 * kVoxel * H, false,
        "FMA7163", Region::HeadTorso);
}

}  // namespace anatomirror::anatomy::detail
