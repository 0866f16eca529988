#pragma once
// Subcommands of the anatomirror program. Each registers its options on the CLI11 app and
// returns a callback result through `*exit_code`.
#include <CLI/CLI.hpp>

namespace anatomirror::apps {

/// `anatomirror track INPUT --out tracked.json --report report.json [--filter …]`
void register_track(CLI::App& app, int* exit_code);

/// `anatomirror anthropometry [DIR]`
void register_anthropometry(CLI::App& app, int* exit_code);

}  // namespace anatomirror::apps
