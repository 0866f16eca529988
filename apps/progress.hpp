#pragma once
// The progress bar the long-running commands print on stderr: "\r<what> [=====     ] i/n frames".
#include <cstddef>
#include <cstdio>

namespace anatomirror::apps {

inline void progress(const char* what, std::size_t i, std::size_t n, bool show) {
  if (!show) return;
  const int width = 30;
  const int filled = n ? static_cast<int>(width * (i + 1) / n) : width;
  std::fprintf(stderr, "\r%s [%.*s%*s] %zu/%zu frames", what, filled, "==============================",
               width - filled, "", i + 1, n);
  if (i + 1 == n) std::fprintf(stderr, "\n");
}

}  // namespace anatomirror::apps
