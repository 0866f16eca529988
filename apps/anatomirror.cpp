// anatomirror: command-line entry. Thin: parse arguments, wire the pipeline, report errors.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>
#include <malloc.h>
#include <opencv2/core/utility.hpp>

#include "commands.hpp"

namespace {

/// Keeps large frame buffers in the heap instead of fresh mmaps, and freed memory with the
/// process: on machines where the first touch of a page is slow (about 10 us per 4 KiB page
/// on the project's build machines) a 1080p software render went from ~68 ms to ~20 ms per
/// frame (docs/BENCHMARKS.md). The same as GLIBC_TUNABLES=glibc.malloc.mmap_threshold=
/// 268435456:glibc.malloc.trim_threshold=1073741824; a GLIBC_TUNABLES of the user's own wins.
void tune_malloc() {
  if (std::getenv("GLIBC_TUNABLES") != nullptr) return;
  mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 1024 * 1024 * 1024);
}

}  // namespace

int main(int argc, char** argv) {
  tune_malloc();
  // OpenCV's own worker threads off: the per-frame pipeline already runs two threads of its
  // own on the two cores (GL and the correction, correct/overlay_pipeline.hpp), and the
  // correction is meant for one core; OpenCV's pool only competed with them
  // (docs/BENCHMARKS.md, BM_PipelineFrame's third argument).
  cv::setNumThreads(1);
  CLI::App app{"anatomirror: anatomical augmented reality after Bauer et al. 2017"};
  app.set_version_flag("--version", std::string("anatomirror ") + ANATOMIRROR_VERSION);
  app.require_subcommand(1);
  int exit_code = 0;
  anatomirror::apps::register_track(app, &exit_code);
  anatomirror::apps::register_anthropometry(app, &exit_code);
  anatomirror::apps::register_model(app, &exit_code);
  anatomirror::apps::register_render(app, &exit_code);
  anatomirror::apps::register_view(app, &exit_code);
  anatomirror::apps::register_synth(app, &exit_code);
  anatomirror::apps::register_inspect(app, &exit_code);
  anatomirror::apps::register_run(app, &exit_code);
  anatomirror::apps::register_calibrate(app, &exit_code);
  anatomirror::apps::register_send(app, &exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return exit_code;
}
