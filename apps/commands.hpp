#pragma once
// Subcommands of the anatomirror program. Each registers its options on the CLI11 app and
// returns a callback result through `*exit_code`.
#include <CLI/CLI.hpp>

namespace anatomirror::apps {

/// `anatomirror track INPUT --out tracked.json --report report.json [--filter …]`
void register_track(CLI::App& app, int* exit_code);

/// `anatomirror anthropometry [DIR]`
void register_anthropometry(CLI::App& app, int* exit_code);

/// `anatomirror model generate|import|info|compare …` (apps/model_command.cpp)
void register_model(CLI::App& app, int* exit_code);

/// `anatomirror render INPUT --out overlay.mp4 …`
void register_render(CLI::App& app, int* exit_code);

/// `anatomirror view INPUT|MODEL`: the live window (GLFW + Dear ImGui)
void register_view(CLI::App& app, int* exit_code);
/// `anatomirror synth --out DIR …`: the virtual Kinect (apps/synth_command.cpp)
void register_synth(CLI::App& app, int* exit_code);
/// `anatomirror inspect INPUT --frame N --out frame.png` (apps/inspect_command.cpp)
void register_inspect(CLI::App& app, int* exit_code);
/// `anatomirror run INPUT --out overlay.mp4 --report run.json`: the whole per-frame pipeline (apps/run_command.cpp)
void register_run(CLI::App& app, int* exit_code);

/// `anatomirror calibrate RECORDING --out user.glb --report calib.json` (apps/calibrate_command.cpp)
void register_calibrate(CLI::App& app, int* exit_code);

/// `anatomirror send INPUT --to osc://HOST:PORT [--schema anatomirror|kinectv2]` (apps/send_command.cpp)
void register_send(CLI::App& app, int* exit_code);

}  // namespace anatomirror::apps
