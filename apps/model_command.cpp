// `anatomirror model generate|import|info|compare`: build, import, inspect and compare anatomy
// models (glTF 2.0 with skins, anatomy/gltf.hpp).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "anatomirror/anatomy/compare.hpp"
#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/anatomy/import.hpp"
#include "commands.hpp"

namespace anatomirror::apps {
namespace {

namespace fs = std::filesystem;
using namespace anatomy;

constexpr int kBadArguments = 2;
constexpr int kFailed = 1;

int fail(const std::string& cmd, const std::string& msg, int code = kFailed) {
  std::cerr << "anatomirror model " << cmd << ": error: " << msg << "\n";
  return code;
}

struct BodyArgs {
  std::string sex = "m";
  double stature_m = 1.75;
  std::string detail = "standard";
};

/// The body and options from the arguments, or the one-line reason they are bad.
Result<std::pair<BodyParameters, GenerateOptions>> body_from(const BodyArgs& a) {
  BodyParameters body;
  auto sex = parse_sex(a.sex);
  if (!sex) return make_error("--sex '", a.sex, "': expected f or m");
  body.sex = *sex;
  body.stature_m = a.stature_m;
  if (Status s = body.validate(); !s) return make_error("--stature ", a.stature_m, ": ", s.error().message);
  GenerateOptions options;
  if (a.detail == "light") options.detail = Detail::Light;
  else if (a.detail == "standard") options.detail = Detail::Standard;
  else return make_error("--detail '", a.detail, "': expected light or standard");
  return std::pair{body, options};
}

void print_counts(const AnatomyModel& m) {
  std::array<std::size_t, kSystemCount> structures{}, vertices{}, triangles{};
  std::array<std::size_t, kRegionCount> region_structures{}, region_vertices{};
  for (const Structure& s : m.structures) {
    const int i = static_cast<int>(s.system), r = static_cast<int>(s.region);
    ++structures[i];
    vertices[i] += s.mesh.positions.size();
    triangles[i] += s.mesh.triangles.size();
    ++region_structures[r];
    region_vertices[r] += s.mesh.positions.size();
  }
  std::printf("%-8s %10s %10s %10s\n", "system", "structures", "vertices", "triangles");
  for (int i = 0; i < kSystemCount; ++i) {
    std::printf("%-8s %10zu %10zu %10zu\n", std::string(name(static_cast<System>(i))).c_str(), structures[i], vertices[i],
                triangles[i]);
  }
  std::printf("%-8s %10zu %10zu %10zu\n", "total", m.structures.size(), m.vertex_count(), m.triangle_count());
  std::printf("\n%-10s %10s %10s\n", "region", "structures", "vertices");
  for (int r = 0; r < kRegionCount; ++r) {
    std::printf("%-10s %10zu %10zu\n", std::string(name(static_cast<Region>(r))).c_str(), region_structures[r],
                region_vertices[r]);
  }
}

int run_generate(const BodyArgs& a, const std::string& out) {
  auto bo = body_from(a);
  if (!bo) return fail("generate", bo.error().message, kBadArguments);
  auto m = generate_anatomy(bo->first, bo->second);
  if (!m) return fail("generate", m.error().message);
  std::printf("generated %s, %.2f m, %s detail\n", std::string(name(m->sex)).c_str(), m->stature_m, a.detail.c_str());
  print_counts(*m);
  if (!out.empty()) {
    if (Status s = write_gltf(*m, out); !s) return fail("generate", s.error().message);
    std::printf("wrote %s\n", out.c_str());
  }
  return 0;
}

int run_import_bp3d(const std::string& dir, const BodyArgs& a, const std::string& out) {
  auto bo = body_from(a);
  if (!bo) return fail("import bodyparts3d", bo.error().message, kBadArguments);
  if (!fs::is_directory(dir)) return fail("import bodyparts3d", dir + ": no such folder", kBadArguments);
  auto gen = generate_anatomy(bo->first, bo->second);
  if (!gen) return fail("import bodyparts3d", "generating the reference model: " + gen.error().message);
  Bp3dImportReport rep;
  auto m = import_bodyparts3d(dir, *gen, {}, &rep);
  if (!m) return fail("import bodyparts3d", m.error().message);
  std::printf("read %d parts into %d structures; BodyParts3D height %.3f m, similarity scale %.4f, fit rms %.3f m over %zu joints\n",
              rep.parts_read, rep.structures, rep.stature_m, rep.scale, rep.fit_rms_m, rep.fit_joints.size());
  for (int j = 0; j < core::kJointCount; ++j) {
    if (!rep.estimated[j]) continue;
    std::printf("  %-14s %.3f m from the generated joint\n", std::string(core::joint_name(core::joint_at(j))).c_str(),
                (rep.joint_centres_A[j] - gen->joints_A[j]).norm());
  }
  if (!rep.filled.empty()) std::printf("from the generated model: %zu structures (skin, lungs, …)\n", rep.filled.size());
  print_counts(*m);
  if (Status s = write_gltf(*m, out); !s) return fail("import bodyparts3d", s.error().message);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

int run_import_meshes(const std::vector<std::string>& files, const std::string& mapping_path, const BodyArgs& a,
                      const std::string& out) {
  auto bo = body_from(a);
  if (!bo) return fail("import meshes", bo.error().message, kBadArguments);
  ImportMapping mapping;
  if (!mapping_path.empty()) {
    auto m = read_mapping(mapping_path);
    if (!m) return fail("import meshes", m.error().message, kBadArguments);
    mapping = *m;
  }
  GenerateOptions light = bo->second;
  light.detail = Detail::Light;
  auto gen = generate_anatomy(bo->first, light);
  if (!gen) return fail("import meshes", "generating the reference skeleton: " + gen.error().message);
  auto m = import_meshes(files, mapping, *gen);
  if (!m) return fail("import meshes", m.error().message);
  print_counts(*m);
  if (Status s = write_gltf(*m, out); !s) return fail("import meshes", s.error().message);
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

int run_info(const std::string& file) {
  if (!fs::exists(file)) return fail("info", file + ": no such file", kBadArguments);
  auto m = read_gltf(file);
  if (!m) return fail("info", m.error().message);
  std::printf("%s: %s, sex %s, stature %.3f m, %zu structures\n", file.c_str(), m->source.c_str(),
              std::string(name(m->sex)).c_str(), m->stature_m, m->structures.size());
  print_counts(*m);
  std::printf("\n%-44s %-7s %-6s %-11s %-14s %9s %9s\n", "structure", "system", "side", "region", "segment", "vertices",
              "triangles");
  for (const Structure& s : m->structures) {
    std::printf("%-44s %-7s %-6s %-11s %-14s %9zu %9zu\n", s.name.c_str(), std::string(name(s.system)).c_str(),
                std::string(name(s.side)).c_str(), std::string(name(s.region)).c_str(),
                std::string(core::joint_name(s.segment)).c_str(), s.mesh.positions.size(), s.mesh.triangles.size());
  }
  return 0;
}

int run_compare(const std::string& dir, const BodyArgs& a, const std::string& markdown, const std::string& json_out) {
  auto bo = body_from(a);
  if (!bo) return fail("compare", bo.error().message, kBadArguments);
  if (!fs::exists(fs::path(dir) / "parts.csv")) return fail("compare", dir + ": no parts.csv (not a BodyParts3D folder)", kBadArguments);
  auto gen = generate_anatomy(bo->first, bo->second);
  if (!gen) return fail("compare", "generating the model: " + gen.error().message);
  Bp3dImportOptions options;
  options.fill_missing = false;
  options.rig = false;
  Bp3dImportReport rep;
  auto ref = import_bodyparts3d(dir, *gen, options, &rep);
  if (!ref) return fail("compare", ref.error().message);
  const Comparison c = compare_models(*gen, *ref);
  const ComparisonSummary& s = c.summary;
  std::printf("BodyParts3D scaled ×%.4f onto the generated %s %.2f m skeleton (fit rms %.3f m)\n", rep.scale,
              std::string(name(gen->sex)).c_str(), gen->stature_m, rep.fit_rms_m);
  std::printf("%d structures in both: %d bones, %d muscles, %d organs\n", s.structures, s.bones, s.muscles, s.organs);
  std::printf("bones within 10%%: %d/%d on length, %d/%d on all three extents\n", s.bones_length_within_10, s.bones,
              s.bones_extents_within_10, s.bones);
  std::printf("median |length diff| %.1f %% (bones %.1f %%), median centroid offset %.3f m\n", s.median_abs_length_diff_pct,
              s.median_bone_abs_length_diff_pct, s.median_centroid_offset_m);
  std::printf("%zu generated structures have no BodyParts3D counterpart, %zu BodyParts3D structures none generated\n",
              s.only_generated.size(), s.only_reference.size());
  auto write = [](const std::string& path, const std::string& text) {
    std::ofstream out(path);
    out << text;
    return static_cast<bool>(out);
  };
  if (!markdown.empty() && !write(markdown, comparison_markdown(c))) return fail("compare", markdown + ": cannot write");
  if (!json_out.empty() && !write(json_out, comparison_json(c))) return fail("compare", json_out + ": cannot write");
  return 0;
}

void add_body_options(CLI::App* cmd, BodyArgs* a) {
  cmd->add_option("--sex", a->sex, "f or m")->capture_default_str();
  cmd->add_option("--stature", a->stature_m, "stature, m (1.2 .. 2.3)")->capture_default_str();
  cmd->add_option("--detail", a->detail, "light or standard")->capture_default_str();
}

}  // namespace

void register_model(CLI::App& app, int* exit_code) {
  CLI::App* model = app.add_subcommand("model", "Generate, import, inspect and compare anatomy models (glTF)");
  model->require_subcommand(1);

  struct Args {
    BodyArgs body;
    std::string out, dir, mapping, file, markdown, json;
    std::vector<std::string> files;
  };
  auto gen = std::make_shared<Args>();
  CLI::App* generate = model->add_subcommand("generate", "Generate the parametric anatomy; print counts per system");
  add_body_options(generate, &gen->body);
  generate->add_option("--out", gen->out, "write the model (.glb or .gltf)");
  generate->callback([gen, exit_code]() { *exit_code = run_generate(gen->body, gen->out); });

  CLI::App* import = model->add_subcommand("import", "Import anatomy from other sources");
  import->require_subcommand(1);
  auto bp = std::make_shared<Args>();
  CLI::App* bp3d = import->add_subcommand("bodyparts3d", "BodyParts3D, aligned to a generated skeleton");
  bp3d->add_option("dir", bp->dir, "BodyParts3D folder (parts.csv, meshes/)")->required();
  bp3d->add_option("--out", bp->out, "output model (.glb or .gltf)")->required();
  add_body_options(bp3d, &bp->body);
  bp3d->callback([bp, exit_code]() { *exit_code = run_import_bp3d(bp->dir, bp->body, bp->out); });
  auto me = std::make_shared<Args>();
  CLI::App* meshes = import->add_subcommand("meshes", "OBJ/STL/glTF files described by a JSON mapping");
  meshes->add_option("files", me->files, "mesh files or folders")->required();
  meshes->add_option("--mapping", me->mapping, "mapping file (JSON; docs in anatomy/import.hpp)");
  meshes->add_option("--out", me->out, "output model (.glb or .gltf)")->required();
  add_body_options(meshes, &me->body);
  meshes->callback([me, exit_code]() { *exit_code = run_import_meshes(me->files, me->mapping, me->body, me->out); });

  auto info = std::make_shared<Args>();
  CLI::App* info_cmd = model->add_subcommand("info", "Structures and counts of a model file");
  info_cmd->add_option("file", info->file, "model (.glb or .gltf)")->required();
  info_cmd->callback([info, exit_code]() { *exit_code = run_info(info->file); });

  auto cmp = std::make_shared<Args>();
  cmp->dir = "../shared/data/bodyparts3d";
  CLI::App* compare = model->add_subcommand("compare", "Generated anatomy vs BodyParts3D, structure by structure");
  compare->add_option("--bodyparts3d", cmp->dir, "BodyParts3D folder")->capture_default_str();
  add_body_options(compare, &cmp->body);
  compare->add_option("--markdown", cmp->markdown, "write the table (Markdown)");
  compare->add_option("--json", cmp->json, "write the comparison (JSON)");
  compare->callback([cmp, exit_code]() { *exit_code = run_compare(cmp->dir, cmp->body, cmp->markdown, cmp->json); });
}

}  // namespace anatomirror::apps
