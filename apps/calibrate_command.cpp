// `anatomirror calibrate RECORDING --out user.glb --report calib.json [--html calib.html]`:
// the user's body size from the calibration poses and the silhouette (paper §2.1), the
// user-specific anatomy built around it, and, for a virtual-Kinect recording, the errors
// against its ground truth (which the calibration itself never reads).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/calibrate/anatomy_transfer.hpp"
#include "anatomirror/calibrate/bone_check.hpp"
#include "anatomirror/calibrate/calibration.hpp"
#include "anatomirror/calibrate/user_calibration.hpp"
#include "anatomirror/calibrate/skin_registration.hpp"
#include "anatomirror/kinect/session.hpp"
#include "anatomirror/track/joint_limits.hpp"
#include "anatomirror/track/pose.hpp"
#include "commands.hpp"
#include "write_file.hpp"
#include "report_html.hpp"
#include "tracked_take.hpp"

namespace anatomirror::apps {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using core::JointId;

struct CalibrateArgs {
  std::string input, out = "user.glb", report = "calib.json", html, sex, detail = "standard", systems = "all", clothing = "normal", fit_limbs = "auto";
  std::string skin_registration = "on";
  std::string bodies;  // an .mkv's body-tracking JSON
  bool allow_missing_poses = false;
  bool quiet = false;
};


/// Errors of a skeleton (and its widths) against the truth, in percent.
json errors_against(const track::SkeletonModel& s, const kinect::GroundTruth& truth, double stature_m) {
  json bones = json::object();
  double sum = 0, worst = 0;
  std::string worst_bone;
  for (const core::Bone& bone : core::bones()) {
    const int j = core::index(bone.child);
    const double t = truth.bone_length_m[j], e = s.length_m[j];
    const double pct = 100.0 * std::abs(e - t) / t;
    bones[kinect::bone_name(bone)] = {{"true_m", t}, {"estimated_m", e}, {"error_pct", pct}};
    sum += pct;
    if (pct > worst) {
      worst = pct;
      worst_bone = kinect::bone_name(bone);
    }
  }
  track::Pose rest;
  const core::JointPositions p = track::forward_kinematics(rest, s);
  const double sw = (p[core::index(JointId::ShoulderLeft)] - p[core::index(JointId::ShoulderRight)]).norm();
  const double hw = (p[core::index(JointId::HipLeft)] - p[core::index(JointId::HipRight)]).norm();
  return {{"bone_length_error_pct_mean", sum / core::kBoneCount},
          {"bone_length_error_pct_max", worst},
          {"worst_bone", worst_bone},
          {"stature_error_pct", 100.0 * std::abs(stature_m - truth.stature_m) / truth.stature_m},
          {"shoulder_width_error_pct", 100.0 * std::abs(sw - truth.shoulder_width_m) / truth.shoulder_width_m},
          {"hip_width_error_pct", 100.0 * std::abs(hw - truth.hip_width_m) / truth.hip_width_m},
          {"bones", bones}};
}

/// The key frame on the depth grid, 2x: the user's silhouette, the raw skeleton, the key points.
cv::Mat key_frame_image(const calibrate::Calibration& c, const core::CameraModel& cam,
                        const anatomy::AnatomyModel& model) {
  const auto& bi = c.key_body_index;
  cv::Mat img(bi.height, bi.width, CV_8UC3, cv::Scalar(30, 30, 30));
  for (int v = 0; v < bi.height; ++v) {
    for (int u = 0; u < bi.width; ++u) {
      if (bi.at(u, v) == c.key_slot) img.at<cv::Vec3b>(v, u) = cv::Vec3b(150, 150, 150);
    }
  }
  cv::resize(img, img, cv::Size(), 2.0, 2.0, cv::INTER_NEAREST);
  auto px = [&](const Eigen::Vector2d& uv) { return cv::Point(static_cast<int>(2 * uv.x()), static_cast<int>(2 * uv.y())); };
  // The user's model posed by the frame's Kinect skeleton (no image-space correction): the
  // skin's vertices blue, the bones white: the transferred skeleton inside the silhouette.
  const track::Pose pose = track::solve_pose(core::positions_of(c.key_body), model.skeleton,
                                             track::default_joint_limits());
  const auto X_DA = anatomy::skinning_transforms(model, pose);
  for (const auto& st : model.structures) {
    if (st.system != anatomy::System::Skin && st.system != anatomy::System::Bone) continue;
    const bool bone = st.system == anatomy::System::Bone;
    const cv::Vec3b colour = bone ? cv::Vec3b(255, 255, 255) : cv::Vec3b(230, 140, 40);  // BGR: white, blue
    for (const auto& p : anatomy::skin_structure(st, X_DA, anatomy::Skinning::DualQuaternion)) {
      const auto uv = cam.project(p.cast<double>());
      if (!uv || !cam.contains(*uv)) continue;
      const int u = static_cast<int>(2 * uv->x()), v = static_cast<int>(2 * uv->y());
      if (u >= 0 && v >= 0 && u < img.cols && v < img.rows) img.at<cv::Vec3b>(v, u) = colour;
    }
  }
  for (const core::Bone& bone : core::bones()) {
    const auto a = cam.project(c.key_body[bone.parent].p_D), b = cam.project(c.key_body[bone.child].p_D);
    if (a && b && cam.contains(*a) && cam.contains(*b)) cv::line(img, px(*a), px(*b), cv::Scalar(0, 200, 255), 2, cv::LINE_AA);
  }
  for (const auto& k : c.key_sample.key_points) {
    const cv::Scalar colour = k.reliable ? cv::Scalar(60, 220, 60) : cv::Scalar(60, 60, 230);
    cv::line(img, px(k.uv_a), px(k.uv_b), colour, 1, cv::LINE_AA);
    cv::circle(img, px(k.uv_a), 4, colour, -1, cv::LINE_AA);
    cv::circle(img, px(k.uv_b), 4, colour, -1, cv::LINE_AA);
  }
  return img;
}

/// The model's skin, posed by the key frame's Kinect skeleton, rasterised on the depth grid.
cv::Mat skin_mask(const calibrate::Calibration& c, const core::CameraModel& cam, const anatomy::AnatomyModel& model) {
  cv::Mat mask = cv::Mat::zeros(c.key_body_index.height, c.key_body_index.width, CV_8U);
  const track::Pose pose = track::solve_pose(core::positions_of(c.key_body), model.skeleton,
                                             track::default_joint_limits());
  const auto X_DA = anatomy::skinning_transforms(model, pose);
  for (const auto& st : model.structures) {
    if (st.system != anatomy::System::Skin) continue;
    const auto p = anatomy::skin_structure(st, X_DA, anatomy::Skinning::DualQuaternion);
    std::vector<cv::Point> uv(p.size());
    std::vector<bool> ok(p.size(), false);
    for (std::size_t v = 0; v < p.size(); ++v) {
      const auto q = cam.project(p[v].cast<double>());
      if (!q || !cam.contains(*q)) continue;
      uv[v] = cv::Point(static_cast<int>(std::lround(q->x() * 16)), static_cast<int>(std::lround(q->y() * 16)));
      ok[v] = true;
    }
    for (const auto& t : st.mesh.triangles) {
      if (!ok[t[0]] || !ok[t[1]] || !ok[t[2]]) continue;
      const cv::Point tri[3] = {uv[t[0]], uv[t[1]], uv[t[2]]};
      cv::fillConvexPoly(mask, tri, 3, cv::Scalar(255), cv::LINE_8, 4);  // 4 fractional bits
    }
  }
  return mask;
}

/// One stage of the fit over the silhouette (green both, red the user's only, blue the model's
/// only), cropped to the user; `iou` the overlap of the two over their union.
cv::Mat fit_panel(const calibrate::Calibration& c, const cv::Mat& mask, const cv::Rect& crop, double* iou) {
  const auto& bi = c.key_body_index;
  cv::Mat img(bi.height, bi.width, CV_8UC3, cv::Scalar(30, 30, 30));
  long both = 0, either = 0;
  for (int v = 0; v < bi.height; ++v) {
    for (int u = 0; u < bi.width; ++u) {
      const bool user = bi.at(u, v) == c.key_slot, model = mask.at<std::uint8_t>(v, u) != 0;
      if (user && model) img.at<cv::Vec3b>(v, u) = cv::Vec3b(90, 170, 90);
      else if (user) img.at<cv::Vec3b>(v, u) = cv::Vec3b(60, 60, 220);
      else if (model) img.at<cv::Vec3b>(v, u) = cv::Vec3b(220, 120, 40);
      both += user && model;
      either += user || model;
    }
  }
  *iou = either > 0 ? static_cast<double>(both) / static_cast<double>(either) : 0.0;
  cv::Mat out;
  cv::resize(img(crop), out, cv::Size(), 2.0, 2.0, cv::INTER_NEAREST);
  return out;
}

std::string calibration_html(const json& rep, const std::string& png_name, const std::string& stages_name) {
  using html_detail::esc;
  using html_detail::num;
  std::string h = "<!doctype html><meta charset=utf-8><title>anatomirror calibration</title><style>body{font:14px "
                  "sans-serif;margin:2em;max-width:70em}table{border-collapse:collapse}td,th{border:1px solid "
                  "#ccc;padding:3px 8px;text-align:right}th{background:#eee}td:first-child{text-align:left}</style>";
  h += "<h1>Calibration of " + esc(rep["input"].get<std::string>()) + "</h1>";
  h += "<p>Sex of the template: " + esc(rep["sex"].get<std::string>()) +
       (rep["sex_estimated"].get<bool>() ? " (estimated from the silhouette's widths)" : " (given)") +
       ". Stature " + num(rep["stature_m"].get<double>(), 3) + " m; shoulder joints " +
       num(rep["shoulder_width_m"].get<double>(), 3) + " m apart, hip joints " + num(rep["hip_width_m"].get<double>(), 3) +
       " m. Calibrated in " + num(rep["seconds"].get<double>(), 1) + " s.</p>";
  const bool truth = rep.contains("truth");
  h += "<h2>Bone lengths</h2><table><tr><th>bone</th><th>calibrated (m)</th><th>from</th>";
  if (truth) h += "<th>true (m)</th><th>error %</th><th>stature only, error %</th><th>median of the stream, error %</th>";
  h += "</tr>";
  for (const auto& [name, b] : rep["bone_lengths"].items()) {
    h += "<tr><td>" + esc(name) + "</td><td>" + num(b.get<double>(), 4) + "</td><td>" +
         esc(rep["bone_sources"][name].get<std::string>()) + "</td>";
    if (truth) {
      const auto& t = rep["truth"]["bones"][name];
      h += "<td>" + num(t["true_m"].get<double>(), 4) + "</td><td>" + num(t["error_pct"].get<double>(), 2) + "</td><td>" +
           num(rep["baselines"]["stature_only"]["bones"][name]["error_pct"].get<double>(), 2) + "</td><td>" +
           num(rep["baselines"]["stream_median"]["bones"][name]["error_pct"].get<double>(), 2) + "</td>";
    }
    h += "</tr>";
  }
  h += "</table>";
  if (truth) {
    h += "<h2>Against the ground truth</h2><table><tr><th>error %</th><th>calibrated</th><th>stature only</th><th>median "
         "of the stream</th></tr>";
    for (const char* k : {"bone_length_error_pct_mean", "bone_length_error_pct_max", "stature_error_pct",
                          "shoulder_width_error_pct", "hip_width_error_pct"}) {
      h += std::string("<tr><td>") + k + "</td><td>" + num(rep["truth"][k].get<double>(), 2) + "</td><td>" +
           num(rep["baselines"]["stature_only"][k].get<double>(), 2) + "</td><td>" +
           num(rep["baselines"]["stream_median"][k].get<double>(), 2) + "</td></tr>";
    }
    h += "</table>";
  }
  h += "<h2>Silhouette (T-pose, frame " + std::to_string(rep["key_frame"].get<long>()) +
       ")</h2><p>Grey: the user's body index; orange: the Kinect skeleton; green: the key points (red: not used); "
       "the user's model posed by that skeleton: skin blue, bones white. "
       "Breadths (median over " +
       std::to_string(rep["widths"]["frames"].get<int>()) + " frames): chest " +
       num(rep["widths"]["chest_m"].get<double>(), 3) + " m, waist " + num(rep["widths"]["waist_m"].get<double>(), 3) +
       " m, hips " + num(rep["widths"]["hips_m"].get<double>(), 3) + " m.</p><img src=\"" + esc(png_name) + "\">";
  h += "<h2>The fit after each stage (as paper Fig. 5)</h2><p>The user's skin posed by the same frame's Kinect "
       "skeleton over the silhouette: green both, red the user's only, blue the model's only. Overlap of the two "
       "over their union:";
  for (const auto& st : rep["silhouette_fit"]) {
    h += " " + esc(st["stage"].get<std::string>()) + " " + num(st["silhouette_iou"].get<double>(), 3) + ";";
  }
  h += " (the Kinect skeleton's own offsets stay in all of them).</p><img src=\"" + esc(stages_name) + "\">";
  if (rep.contains("skin_registration")) {
    h += "<h2>Skin registration (paper 2.2)</h2><p>The RMS of each energy's springs after each step, mm (the "
         "clothes' allowance taken off):</p><table><tr><th>step</th><th>E_skeleton</th><th>E_keypoint</th>"
         "<th>E_cloudpoint</th><th>cloud pairs</th></tr>";
    for (const auto& st : rep["skin_registration"]["stages"]) {
      h += "<tr><td>" + esc(st["stage"].get<std::string>()) + "</td><td>" + num(st["skeleton_rms_mm"].get<double>(), 1) +
           "</td><td>" + num(st["keypoint_rms_mm"].get<double>(), 1) + "</td><td>" +
           num(st["cloudpoint_rms_mm"].get<double>(), 1) + "</td><td>" + std::to_string(st["cloud_pairs"].get<int>()) +
           "</td></tr>";
    }
    h += "</table>";
  }
  h += "<h2>Poses</h2><table><tr><th>pose</th><th>held (s)</th></tr>";
  for (const auto& [k, v] : rep["poses"]["longest_s"].items()) {
    h += "<tr><td>" + esc(k) + "</td><td>" + num(v.get<double>(), 1) + "</td></tr>";
  }
  h += "</table>";
  return h;
}

int calibrate_command(const CalibrateArgs& a) {
  const auto t_start = std::chrono::steady_clock::now();
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror calibrate: error: " << msg << "\n";
    return 1;
  };
  const fs::path out_path(a.out), report_path(a.report);
  if (out_path.extension() != ".glb") return fail("--out " + a.out + ": expected a .glb file name");
  for (const fs::path& p : {out_path, report_path}) {
    if (!p.parent_path().empty() && !fs::is_directory(p.parent_path())) {
      return fail(p.string() + ": folder " + p.parent_path().string() + " does not exist");
    }
  }
  calibrate::CalibrationOptions opt;
  opt.require_poses = !a.allow_missing_poses;
  if (!a.sex.empty()) {
    auto s = anatomy::parse_sex(a.sex);
    if (!s) return fail("--sex '" + a.sex + "' (expected f or m)");
    opt.sex = *s;
  }
 const auto allowance = calibrate::clothing_allowance(a.clothing);
  if (!allowance) return fail("--clothing '" + a.clothing + "' (expected tight, normal or loose)");
  opt.shirt_allowance_m = allowance->first;
  opt.trousers_allowance_m = allowance->second;
  if (a.fit_limbs == "auto") {
    // The forearm (bare) always; the legs unless the trousers are loose (their folds hang
    // off the legs by more than the allowance: measured, a loose-trousered shank went 5.7 to
    // 21.7 % off, tight and normal ones 4.0 to 3.0 % on average; docs/BENCHMARKS.md).
    opt.fit_limb = {false, true, a.clothing != "loose", a.clothing != "loose"};
  } else if (a.fit_limbs != "none") {
    opt.fit_limb.fill(false);
    std::stringstream ls(a.fit_limbs);
    std::string item;
    while (std::getline(ls, item, ',')) {
      int found = -1;
      for (int l = 0; l < calibrate::kLimbCount; ++l) {
        if (calibrate::name(static_cast<calibrate::Limb>(l)) == item) found = l;
      }
      if (found < 0) return fail("--fit-limbs: unknown limb '" + item + "' (upper_arm, forearm, thigh, shank or none)");
      opt.fit_limb[found] = true;
    }
  } else {
    opt.fit_limb.fill(false);
  }
  if (a.detail != "standard" && a.detail != "light") return fail("--detail '" + a.detail + "' (expected standard or light)");
  std::array<bool, anatomy::kSystemCount> systems{true, true, true, true};
  if (a.systems != "all") {
    systems.fill(false);
    std::stringstream ss(a.systems);
    std::string item;
    while (std::getline(ss, item, ',')) {
      auto s = anatomy::parse_system(item);
      if (!s) return fail("--systems: unknown system '" + item + "' (skin, bone, muscle, organ or all)");
      systems[static_cast<int>(*s)] = true;
    }
  }

  auto source_r = open_input(a.input, a.bodies);
  if (!source_r) return fail(source_r.error().message);
  io::FrameSource& source = **source_r;
  auto stream_r = bodies_of(source);
  if (!stream_r) return fail(stream_r.error().message);
  const core::BodyStream& stream = *stream_r;
  if (stream.frames.empty()) return fail(source.info().source + ": no frames");
  // The user: the body seen in most frames (docs/RELIABILITY.md, "Two bodies").
  const auto user_id = most_seen_body(stream);
  if (!user_id) return fail(source.info().source + ": no body in any frame");
  const std::uint64_t user = *user_id;
  const bool show = !a.quiet && isatty(STDERR_FILENO);
  std::string shown;
  auto progress_fn = [&](const std::string& stage, double f) {
    if (!a.quiet && stage != shown) {
      std::fprintf(stderr, "%s%s", shown.empty() ? "" : "\n", ("calibrate: " + stage).c_str());
      shown = stage;
    }
    if (show) std::fprintf(stderr, "\rcalibrate: %s %3.0f%%", stage.c_str(), 100.0 * f);
  };
  // The whole of paper §2 in the library: size, anatomy, limbs, skin registration, transfer, checks.
  calibrate::UserCalibrationOptions uo;
  uo.calibration = opt;
  uo.generate.detail = a.detail == "light" ? anatomy::Detail::Light : anatomy::Detail::Standard;
  uo.generate.systems = systems;
  uo.skin_registration = a.skin_registration == "on";
  auto user_r = calibrate::calibrate_user(source, stream, user, uo, progress_fn);
  if (!a.quiet && !shown.empty()) std::fprintf(stderr, "\n");
  if (!user_r) return fail(user_r.error().message);
  calibrate::UserCalibration& uc = *user_r;
  calibrate::Calibration& cal = uc.calibration;
  const calibrate::BodySize& size = cal.size;
  anatomy::AnatomyModel* model = &uc.anatomy;
  const calibrate::LimbFit& limbs = uc.limbs;
  const auto& radius_before = uc.radius_before;
  const auto& radius_after = uc.radius_after;
  const auto& radius_registered = uc.radius_registered;
  const calibrate::TorsoBreadths& breadths_before = uc.breadths_before;
  const calibrate::TorsoBreadths& breadths_after = uc.breadths_after;
  const std::optional<calibrate::SkinRegistration>& registration = uc.registration;
  const std::optional<calibrate::TransferReport>& transfer = uc.transfer;
  auto t0 = std::chrono::steady_clock::now();
  // The fit of the silhouette after each stage (paper Fig. 5), on light skins of the same
  // frame: the template at the stature alone, the calibrated skeleton, and with the girth
  // and the forearms.
  t0 = std::chrono::steady_clock::now();
  struct Stage {
    std::string name;
    cv::Mat mask;
    double iou = 0;
  };
  std::vector<Stage> stage_fits;
  {
    anatomy::GenerateOptions skin_only;
    skin_only.detail = anatomy::Detail::Light;
    skin_only.systems = {true, false, false, false};
    anatomy::BodyParameters plain = size.body;
    plain.girth = plain.shoulder_width = plain.hip_width = 1.0;
    auto template_model = anatomy::generate_anatomy(plain, skin_only);
    auto skeleton_model = anatomy::generate_anatomy(plain, skin_only, size.skeleton);
    auto final_model = anatomy::generate_anatomy(size.body, skin_only, size.skeleton);
    if (!template_model || !skeleton_model || !final_model) return fail("the fit's stage images: cannot build a skin");
    calibrate::fit_limbs(*final_model, size, opt);
    stage_fits.push_back({"template scaled to the stature", skin_mask(cal, source.info().depth_camera, *template_model)});
    stage_fits.push_back({"calibrated skeleton", skin_mask(cal, source.info().depth_camera, *skeleton_model)});
    stage_fits.push_back({"with girth and forearms", skin_mask(cal, source.info().depth_camera, *final_model)});
    if (registration) stage_fits.push_back({"skin registered", skin_mask(cal, source.info().depth_camera, *model)});
  }
  cv::Rect crop(0, 0, cal.key_body_index.width, cal.key_body_index.height);
  {
    int u0 = crop.width, v0 = crop.height, u1 = 0, v1 = 0;
    for (int v = 0; v < cal.key_body_index.height; ++v) {
      for (int u = 0; u < cal.key_body_index.width; ++u) {
        if (cal.key_body_index.at(u, v) != cal.key_slot) continue;
        u0 = std::min(u0, u), v0 = std::min(v0, v), u1 = std::max(u1, u), v1 = std::max(v1, v);
      }
    }
    if (u1 > u0 && v1 > v0) crop = cv::Rect(u0, v0, u1 - u0 + 1, v1 - v0 + 1) & cv::Rect(0, 0, crop.width, crop.height);
    const int m = 12;
    crop = cv::Rect(crop.x - m, crop.y - m, crop.width + 2 * m, crop.height + 2 * m) &
           cv::Rect(0, 0, cal.key_body_index.width, cal.key_body_index.height);
  }
  std::vector<cv::Mat> panels;
  for (auto& st : stage_fits) panels.push_back(fit_panel(cal, st.mask, crop, &st.iou));
  cal.stage_s.emplace_back("fit_images", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  const calibrate::BoneCheck& check = uc.check;  // rules R04–R05 of paper §2.3
  const fs::path tmp_glb = out_path.parent_path() / (out_path.stem().string() + ".part.glb");
  if (Status s = anatomy::write_gltf(*model, tmp_glb.string()); !s) return fail(s.error().message);

  // ---- the report ----
  json rep;
  rep["format"] = "anatomirror-calibration";
  rep["version"] = 1;
  rep["software_version"] = ANATOMIRROR_VERSION;
  rep["input"] = source.info().source;
  rep["body_id"] = std::to_string(user);
  rep["sex"] = std::string(anatomy::name(size.body.sex));
  rep["sex_estimated"] = size.sex_estimated;
  rep["stature_m"] = size.stature_m;
  rep["stature_silhouette_m"] = size.stature_silhouette_m;
  rep["shoulder_width_m"] = size.shoulder_width_m;
  rep["hip_width_m"] = size.hip_width_m;
  json lengths = json::object(), sources = json::object(), fits = json::object();
  for (const core::Bone& bone : core::bones()) {
    const int j = core::index(bone.child);
    const std::string n = kinect::bone_name(bone);
    lengths[n] = size.skeleton.length_m[j];
    sources[n] = calibrate::name(size.source[j]);
    const auto& f = size.fit[j];
    fits[n] = {{"length_m", f.length_m}, {"samples", f.samples}, {"residual_mm", f.residual_mm},
               {"turned_deg", f.spread_rad * 180.0 / M_PI}, {"turned_enough", f.reliable}, {"offset_mm", f.offset_mm},
               {"sd_mm", 1000.0 * f.sd_m},
               {"weight", f.weight}};
  }
  rep["bone_lengths"] = lengths;
  rep["bone_sources"] = sources;
  rep["bone_fits"] = fits;
  rep["body_parameters"] = {{"stature_m", size.body.stature_m}, {"shoulder_width", size.body.shoulder_width},
                            {"hip_width", size.body.hip_width}, {"girth", size.body.girth},
                            {"muscle_bulk", size.body.muscle_bulk}};
  rep["clothing"] = a.clothing;
  rep["widths"] = {{"chest_m", size.chest_m}, {"waist_m", size.waist_m}, {"hips_m", size.hips_m},
                   {"frames", size.silhouette_frames},
                   {"template", {{"chest_m", size.template_breadths.chest_m}, {"waist_m", size.template_breadths.waist_m},
                                 {"hips_m", size.template_breadths.hips_m}}}};
  json kp = json::array();
  for (const auto& k : cal.key_sample.key_points) {
    kp.push_back({{"link", k.link}, {"width_m", k.width_m}, {"reliable", k.reliable},
                  {"uv", {k.uv_a.x(), k.uv_a.y(), k.uv_b.x(), k.uv_b.y()}},
                  {"p_D_m", {k.p_a_D.x(), k.p_a_D.y(), k.p_a_D.z(), k.p_b_D.x(), k.p_b_D.y(), k.p_b_D.z()}}});
  }
  rep["key_frame"] = cal.key_frame;
  rep["key_points"] = kp;
  // The residual of each energy the calibration minimises (so far: the bones' sphere fits).
  double res_ss = 0;
  int res_n = 0;
  for (const auto& f : size.fit) {
    if (f.samples > 0) {
      res_ss += f.residual_mm * f.residual_mm * f.samples;
      res_n += f.samples;
    }
  }
  rep["residuals"] = {{"bone_fit_rms_mm", res_n ? std::sqrt(res_ss / res_n) : 0.0}};
  auto breadths_json = [](const calibrate::TorsoBreadths& b) {
    return json{{"chest_m", b.chest_m}, {"waist_m", b.waist_m}, {"hips_m", b.hips_m}};
  };
  if (registration) {
    json st = json::array();
    for (const auto& e : registration->stages) {
      st.push_back({{"stage", e.stage}, {"skeleton_rms_mm", e.skeleton_mm}, {"keypoint_rms_mm", e.keypoint_mm},
                    {"cloudpoint_rms_mm", e.cloud_mm}, {"keypoints", e.keypoints}, {"cloud_pairs", e.cloud_pairs}});
    }
    json frames = json::object();
    for (const auto& f : registration->frames) {
      frames[std::string(core::joint_name(f.joint))] = {{"scale", {f.scale.x(), f.scale.y(), f.scale.z()}},
                                                        {"translation_mm", f.translation_mm}, {"rotation_deg", f.rotation_deg}};
    }
    rep["skin_registration"] = {{"stages", st}, {"frames", frames}, {"iterations", registration->iterations},
                                {"pose_shift_mm", registration->pose_shift_mm},
                                {"pose_rotation_deg_max", registration->pose_rotation_deg_max},
                                {"mean_displacement_mm", registration->mean_displacement_mm},
                                {"max_displacement_mm", registration->max_displacement_mm},
                                {"seconds", registration->seconds},
                                {"torso_breadths_before", breadths_json(breadths_before)},
                                {"torso_breadths_after", breadths_json(breadths_after)}};
    if (transfer) {
      rep["anatomy_transfer"] = {
          {"grid", {transfer->grid_size[0], transfer->grid_size[1], transfer->grid_size[2]}},
          {"grid_unknowns", transfer->grid_unknowns},
          {"solver_iterations_skin", transfer->solver_iterations_skin},
          {"solver_iterations_tissue", transfer->solver_iterations_tissue},
          {"bone_frames", transfer->bone_frames}, {"joint_pins", transfer->joint_pins},
          {"bone_contacts", transfer->bone_contacts}, {"max_bone_bend_mm", transfer->max_bone_bend_mm},
          {"max_symmetry_diff_pct", transfer->max_symmetry_diff_pct}, {"max_pin_drift_mm", transfer->max_pin_drift_mm},
          {"inner_vertices_outside_skin_before", transfer->inner_vertices_outside_skin_before},
          {"inner_vertices_outside_skin", transfer->inner_vertices_outside_skin}, {"seconds", transfer->seconds}};
      json pushed = json::array();
      for (const auto& o : transfer->most_pushed_out) {
        pushed.push_back({{"structure", o.structure}, {"before", o.before}, {"after", o.after}});
      }
      rep["anatomy_transfer"]["most_pushed_out"] = pushed;
    }
    const auto& last = registration->stages.back();
    rep["residuals"]["skeleton_rms_mm"] = last.skeleton_mm;
    rep["residuals"]["keypoint_rms_mm"] = last.keypoint_mm;
    rep["residuals"]["cloudpoint_rms_mm"] = last.cloud_mm;
  }
  json poses = {{"longest_s", json::object()}, {"holds", json::array()}, {"missing", cal.poses.problems()}};
  for (int p = 0; p < calibrate::kCalibrationPoseCount; ++p) {
    poses["longest_s"][calibrate::pose_key(static_cast<calibrate::CalibrationPose>(p))] = cal.poses.longest_s[p];
  }
  for (const auto& h : cal.poses.holds) {
    poses["holds"].push_back({{"pose", calibrate::pose_key(h.pose)}, {"first", h.first}, {"last", h.last}, {"seconds", h.seconds}});
  }
  rep["poses"] = poses;
  rep["notes"] = size.notes;
  json lj = json::object();
  for (int l = 0; l < calibrate::kLimbCount; ++l) {
    lj[calibrate::name(static_cast<calibrate::Limb>(l))] = {
        {"silhouette_width_m", size.limb_width_m[l]}, {"samples", size.limb_width_samples[l]},
        {"without_clothes_m", limbs.silhouette_m[l]}, {"model_width_m", limbs.model_m[l]}, {"scale", limbs.scale[l]}};
  }
  rep["limbs"] = lj;
  json fit_stages = json::array();
  for (const auto& st : stage_fits) fit_stages.push_back({{"stage", st.name}, {"silhouette_iou", st.iou}});
  rep["silhouette_fit"] = fit_stages;
  json gaps = json::object();
  for (const auto& g : check.joints) {
    gaps[std::string(core::joint_name(g.joint))] = {{"gap_mm", g.gap_mm}, {"parent_bone", g.parent_bone},
                                                     {"child_bone", g.child_bone}};
  }
  rep["bone_check"] = {{"joint_gap_mm_max", check.max_gap_mm}, {"joint_gap_mm_mean", check.mean_gap_mm},
                       {"worst_joint", check.worst_joint}, {"joints", gaps},
                       {"pairs_checked", check.pairs_checked}, {"pairs_interpenetrating", check.pairs_interpenetrating},
                       {"vertices_inside", check.vertices_inside}, {"vertices", check.vertices},
                       {"max_depth_mm", check.max_depth_mm}, {"worst_pair", check.worst_pair}};
  json stages = json::object();
  for (const auto& [k, v] : cal.stage_s) stages[k] = v;
  rep["stage_s"] = stages;

  // Against the ground truth, when there is one (read here, after the calibration): a
  // recording's ground_truth.json and truth/subject.glb, or the virtual Kinect played live.
  std::optional<kinect::GroundTruth> truth;
  std::optional<anatomy::AnatomyModel> true_model_read;
  const anatomy::AnatomyModel* true_model = nullptr;
  if (const fs::path gt = kinect::ground_truth_beside(a.input); !gt.empty()) {
    auto t = kinect::read_ground_truth(gt);
    if (!t) return fail(t.error().message);
    truth = std::move(*t);
    const fs::path true_anatomy = gt.parent_path() / "truth" / "subject.glb";
    if (fs::exists(true_anatomy)) {
      auto m = anatomy::read_gltf(true_anatomy.string());
      if (!m) return fail(m.error().message);
      true_model_read = std::move(*m);
      true_model = &*true_model_read;
    }
  } else if (auto live = kinect::live_ground_truth(source)) {
    truth = std::move(*live);
    true_model = kinect::live_true_anatomy(source);
  }
  if (truth) {
    // The limbs' radii against the subject's true anatomy (its skin, without the clothes).
    if (true_model != nullptr) {
      double before_sum = 0, after_sum = 0, registered_sum = 0;
      for (int l = 0; l < calibrate::kLimbCount; ++l) {
        const double t = calibrate::limb_radius(*true_model, static_cast<calibrate::Limb>(l));
        if (!(t > 0)) continue;
        auto& j = rep["limbs"][calibrate::name(static_cast<calibrate::Limb>(l))];
        j["true_radius_m"] = t;
        j["radius_error_pct_before"] = 100.0 * std::abs(radius_before[l] - t) / t;
        j["radius_error_pct_after"] = 100.0 * std::abs(radius_after[l] - t) / t;
        j["radius_error_pct_registered"] = 100.0 * std::abs(radius_registered[l] - t) / t;
        before_sum += j["radius_error_pct_before"].get<double>();
        after_sum += j["radius_error_pct_after"].get<double>();
        registered_sum += j["radius_error_pct_registered"].get<double>();
      }
      rep["limb_radius_error_pct_before"] = before_sum / calibrate::kLimbCount;
      rep["limb_radius_error_pct_after"] = after_sum / calibrate::kLimbCount;
      rep["limb_radius_error_pct_registered"] = registered_sum / calibrate::kLimbCount;
      // The torso's breadths of the user's skin against the subject's (paper: 2.5 % between clothes).
      const calibrate::TorsoBreadths tb = calibrate::torso_breadths(*true_model);
      auto err = [](double e, double t) { return t > 0 ? 100.0 * std::abs(e - t) / t : 0.0; };
      auto mean_err = [&](const calibrate::TorsoBreadths& b) {
        return (err(b.chest_m, tb.chest_m) + err(b.waist_m, tb.waist_m) + err(b.hips_m, tb.hips_m)) / 3.0;
      };
      rep["torso_breadths"] = {{"true", breadths_json(tb)}, {"before_registration", breadths_json(breadths_before)},
                               {"after_registration", breadths_json(breadths_after)}};
      rep["torso_breadth_error_pct_before"] = mean_err(breadths_before);
      rep["torso_breadth_error_pct_after"] = mean_err(breadths_after);
    }
    json e = errors_against(size.skeleton, *truth, size.stature_m);
    for (auto it = e.begin(); it != e.end(); ++it) rep[it.key()] = it.value();
    rep.erase("bones");
    rep["truth"] = e;
    anatomy::BodyParameters baseline = size.body;
    baseline.shoulder_width = baseline.hip_width = baseline.girth = 1.0;
    const track::SkeletonModel stature_only = anatomy::skeleton_for(baseline);
    rep["baselines"]["stature_only"] = errors_against(stature_only, *truth, anatomy::stature_of(stature_only));
    rep["baselines"]["stature_only"]["what"] = "the template scaled to the calibrated stature alone";
    auto median = track::estimate_skeleton_model(stream, user);
    if (median) {
      rep["baselines"]["stream_median"] = errors_against(*median, *truth, anatomy::stature_of(*median));
      rep["baselines"]["stream_median"]["what"] = "per bone the median length over the stream (what track and run use)";
    }
  }
  rep["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  if (!a.html.empty()) {
    const fs::path html_path(a.html);
    const fs::path png = html_path.parent_path() / (html_path.stem().string() + "_silhouette.png");
    if (!cv::imwrite(png.string(), key_frame_image(cal, source.info().depth_camera, *model))) {
      return fail(png.string() + ": cannot write");
    }
    cv::Mat strip;
    cv::hconcat(panels, strip);
    const fs::path stages_png = html_path.parent_path() / (html_path.stem().string() + "_stages.png");
    if (!cv::imwrite(stages_png.string(), strip)) return fail(stages_png.string() + ": cannot write");
    if (Status s = write_atomically(html_path, calibration_html(rep, png.filename().string(), stages_png.filename().string())); !s) return fail(s.error().message);
  }
  if (Status s = write_atomically(report_path, rep.dump(2) + "\n"); !s) return fail(s.error().message);
  std::error_code ec;
  fs::rename(tmp_glb, out_path, ec);
  if (ec) return fail(out_path.string() + ": " + ec.message());

  std::printf("%s: %s, stature %.3f m, shoulders %.3f m, hips %.3f m; %d bones fitted, %d from the template\n",
              source.info().source.c_str(), std::string(anatomy::name(size.body.sex)).c_str(), size.stature_m,
              size.shoulder_width_m, size.hip_width_m,
              static_cast<int>(std::count(size.source.begin() + 1, size.source.end(), calibrate::LengthSource::SphereFit)),
              static_cast<int>(std::count(size.source.begin() + 1, size.source.end(), calibrate::LengthSource::Template)));
  if (rep.contains("truth")) {
    std::printf("  against the ground truth: bone length error %.2f%% mean, %.2f%% max (%s); stature %.2f%%, shoulders "
                "%.2f%%, hips %.2f%%\n",
                rep["truth"]["bone_length_error_pct_mean"].get<double>(), rep["truth"]["bone_length_error_pct_max"].get<double>(),
                rep["truth"]["worst_bone"].get<std::string>().c_str(), rep["truth"]["stature_error_pct"].get<double>(),
                rep["truth"]["shoulder_width_error_pct"].get<double>(), rep["truth"]["hip_width_error_pct"].get<double>());
    std::printf("  stature-only baseline: %.2f%% mean, %.2f%% max\n",
                rep["baselines"]["stature_only"]["bone_length_error_pct_mean"].get<double>(),
                rep["baselines"]["stature_only"]["bone_length_error_pct_max"].get<double>());
  }
  if (registration) {
    const auto &first = registration->stages.front(), &last = registration->stages.back();
    std::printf("  skin registration: point cloud %.1f -> %.1f mm RMS, key points %.1f -> %.1f mm (%.2f s)\n",
                first.cloud_mm, last.cloud_mm, first.keypoint_mm, last.keypoint_mm, registration->seconds);
    if (transfer) {
      std::printf("  anatomy transfer: %d bone frames, inner vertices outside the skin %zu -> %zu, longest bone bent "
                  "%.2f mm (%.2f s)\n",
                  transfer->bone_frames, transfer->inner_vertices_outside_skin_before,
                  transfer->inner_vertices_outside_skin, transfer->max_bone_bend_mm, transfer->seconds);
    }
  }
  if (check.vertices > 0) {
    std::printf("  bones: joint gaps %.1f mm mean, %.1f mm at most (%s); %d of %d bone vertices inside another bone "
                "(%d pairs, %.1f mm deep at most)\n",
                check.mean_gap_mm, check.max_gap_mm, check.worst_joint.c_str(), check.vertices_inside, check.vertices,
                check.pairs_interpenetrating, check.max_depth_mm);
  }
  std::printf("wrote %s and %s%s%s (%.1f s)\n", out_path.string().c_str(), report_path.string().c_str(),
              a.html.empty() ? "" : " and ", a.html.c_str(), rep["seconds"].get<double>());
  return 0;
}

}  // namespace

void register_calibrate(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate", "The user's body size from the calibration poses and the silhouette (paper 2.1), and their anatomy");
  cmd->add_option("input", args->input, "recording with the calibration poses, depth and body index, or 'builtin[:...]'")
      ->required();
  cmd->add_option("--out", args->out, "the user's anatomy (.glb, for render, view and run --user)")->capture_default_str();
  cmd->add_option("--report", args->report, "calibration report (JSON)")->capture_default_str();
  cmd->add_option("--html", args->html, "also a page with the measurements and the silhouette (and NAME_silhouette.png)");
  cmd->add_option("--bodies", args->bodies, "an Azure Kinect / Femto .mkv: the Body Tracking SDK's JSON (default: found beside it)");
  cmd->add_option("--sex", args->sex, "sex of the template: f or m (default: estimated from the silhouette)");
  cmd->add_option("--clothing", args->clothing, "what the user wears: tight, normal or loose (taken off the silhouette's widths)")
      ->capture_default_str();
  cmd->add_option("--fit-limbs", args->fit_limbs,
                  "limbs whose thickness is taken from the T-pose silhouette: comma-separated upper_arm, forearm, thigh, "
                  "shank; none; or auto (the forearms, and the legs unless --clothing loose)")
      ->capture_default_str();
  cmd->add_option("--detail", args->detail, "anatomy detail: standard or light")->capture_default_str();
  cmd->add_option("--systems", args->systems, "systems in the model: skin,bone,muscle,organ or all")->capture_default_str();
  cmd->add_option("--skin-registration", args->skin_registration,
                  "fit the skin to the T-pose's point cloud and key points (paper 2.2): on or off")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  cmd->add_flag("--allow-missing-poses", args->allow_missing_poses,
                "go on when the elbow or a knee flexion is missing (bones that did not turn keep the template's length)");
  cmd->add_flag("-q,--quiet", args->quiet, "no progress display");
  cmd->callback([args, exit_code] { *exit_code = calibrate_command(*args); });
}

}  // namespace anatomirror::apps
