#pragma once
// Small robust statistics the calibration's stages share.
#include <algorithm>
#include <vector>

namespace anatomirror::calibrate::detail {

/// The median (upper middle for an even count); 0 for none.
inline double median(std::vector<double> x) {
  if (x.empty()) return 0.0;
  const auto mid = x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2);
  std::nth_element(x.begin(), mid, x.end());
  return *mid;
}

}  // namespace anatomirror::calibrate::detail
