// anatomirror: command-line entry. Thin: parse arguments, wire the pipeline, report errors.
#include <CLI/CLI.hpp>
#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"anatomirror: anatomical augmented reality (Bauer et al. 2017)"};
  app.require_subcommand(1);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
