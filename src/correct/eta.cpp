/// \file
/// η per region (correct/eta.hpp).

#include "anatomirror/correct/eta.hpp"

#include <cmath>
#include <algorithm>
#include <limits>

namespace anatomirror::correct {

Result<EtaFrame> measure_eta(const std::array<render::ImageRGBA8, anatomy::kRegionCount>& layers,
                             const core::BodyIndexImage& body_index, std::uint8_t slot, std::uint8_t min_alpha,
                             const PixelBox* box) {
  if (min_alpha == 0) return make_error("measure_eta: min_alpha 0 counts every pixel. Violated constraint: >= 1");
  const int W = body_index.width, H = body_index.height;
  if (W <= 0 || H <= 0) return make_error("measure_eta: empty body index");
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    if (layers[r].width != W || layers[r].height != H) {
      return make_error("measure_eta: region layer ", r, " is ", layers[r].width, " x ", layers[r].height,
                        " px, the body index ", W, " x ", H);
    }
  }
  EtaFrame e;
  long covered = 0, all = 0, all_inside = 0;
  PixelBox b{0, 0, W - 1, H - 1};
  if (box != nullptr) {
    b = {std::max(0, box->u0), std::max(0, box->v0), std::min(W - 1, box->u1), std::min(H - 1, box->v1)};
  }
  for (int v = b.v0; v <= b.v1; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * W;
    for (int u = b.u0; u <= b.u1; ++u) {
      const std::size_t i = row + u;
      const bool user = body_index.index[i] == slot;
      e.user_pixels += user;
      bool any = false;
      for (int r = 0; r < anatomy::kRegionCount; ++r) {
        if (layers[r].rgba[i * 4 + 3] < min_alpha) continue;
        any = true;
        ++e.anatomy_pixels[r];
        e.inside_pixels[r] += user;
      }
      covered += any && user;
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int r = 0; r < anatomy::kRegionCount; ++r) {
    e.eta[r] = e.anatomy_pixels[r] > 0 ? static_cast<double>(e.inside_pixels[r]) / e.anatomy_pixels[r] : nan;
    all += e.anatomy_pixels[r];
    all_inside += e.inside_pixels[r];
  }
  e.eta_all = all > 0 ? static_cast<double>(all_inside) / all : nan;
  e.coverage = e.user_pixels > 0 ? static_cast<double>(covered) / e.user_pixels : nan;
  return e;
}

}  // namespace anatomirror::correct
