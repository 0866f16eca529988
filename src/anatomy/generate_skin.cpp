// The skin: one closed surface of the whole body (paper §2: the skin layer the mirror image is
// registered to), the smooth union of the outer form of soft_body.hpp.
#include "builder.hpp"
#include "soft_body.hpp"
#include "soft_decimate.hpp"

namespace anatomirror::anatomy::detail {

namespace {

/// Blend widths (× stature): within the head, trunk and legs and within an arm (soft
/// transitions), and where an arm meets the trunk (a narrow fold, so that arms hanging a
/// centimetre from the flanks stay apart).
constexpr double kBlend = 0.012;
constexpr double kLimbJoin = 0.003;
/// Voxel size of the skin at Standard detail (9 mm at 1.75 m, the coarsest at which hands and feet stay whole), and
/// its vertex budget after simplification.
constexpr double kVoxel = 0.0051;  // × stature
constexpr std::size_t kMaxVertices = 12000;

}  // namespace

void add_skin(Builder& b) {
  const soft::BodyForm body = soft::body_form(b);
  const double H = body.H;
  // Each part with the anatomy region its skin moves with (rigging keeps a vertex's weights in
  // the region of the nearest part): the deltoid's skin with the arm, the buttocks' with the
  // pelvis.
  std::vector<std::pair<Shape, Region>> parts = {
      {body.trunk, Region::HeadTorso}, {body.neck, Region::HeadTorso}, {body.head, Region::HeadTorso},
      {body.face, Region::HeadTorso}};
  for (const Shape& s : body.extras) parts.emplace_back(s, Region::HeadTorso);
  std::vector<Shape> groups;  // head, trunk and legs (the thighs blend into the hips), then each arm
  for (Side side : {Side::Right, Side::Left}) {
    const int k = side == Side::Right ? 0 : 1;
    const Region leg = side == Side::Right ? Region::RightLeg : Region::LeftLeg;
    parts.insert(parts.end(), {{body.shoulder[k], Region::HeadTorso},
                               {body.buttock[k], Region::HeadTorso},
                               {body.leg[k].skin(0.0), leg},
                               {body.foot[k], leg}});
  }
  {
    std::vector<Shape> torso;
    for (const auto& [shape, region] : parts) torso.push_back(shape);
    groups.push_back(soft::merge(torso, kBlend * H));
  }
  for (Side side : {Side::Right, Side::Left}) {
    const int k = side == Side::Right ? 0 : 1;
    const Region arm = side == Side::Right ? Region::RightArm : Region::LeftArm;
    const Shape arm_skin = body.arm[k].skin(0.0);
    parts.insert(parts.end(), {{body.deltoid[k], arm}, {arm_skin, arm}, {body.hand[k], arm}});
    groups.push_back(soft::merge({body.deltoid[k], arm_skin, body.hand[k]}, kBlend * H));
  }
  if (soft::add_simplified(b, "skin", System::Skin, Side::None, core::JointId::SpineBase, soft::merge(groups, kLimbJoin * H),
                           kVoxel * H, kMaxVertices, "FMA7163", Region::HeadTorso)) {
    Builder::label_regions(b.structures().back(), parts);
  }
}

}  // namespace anatomirror::anatomy::detail
