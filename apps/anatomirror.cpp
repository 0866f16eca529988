// anatomirror: command-line entry. Thin: parse arguments, wire the pipeline, report errors.
#include <CLI/CLI.hpp>
#include <iostream>

#include "commands.hpp"

int main(int argc, char** argv) {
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
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return exit_code;
}
