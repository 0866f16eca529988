// The calibration over a recording (calibrate/calibration.hpp).
#include "anatomirror/calibrate/calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "anatomirror/track/pose.hpp"
#include "stats.hpp"

namespace anatomirror::calibrate {

using core::JointId;
using Eigen::Vector3d;

namespace {

/// The median of the positive values (a breadth or height of 0 was not measured).
double median_positive(std::vector<double> x) {
  x.erase(std::remove_if(x.begin(), x.end(), [](double v) { return !(v > 0); }), x.end());
  return detail::median(std::move(x));
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The template's sex, when none is given: the one whose hips-to-waist breadth ratio is nearer
// the silhouette's (the female template's hips are wider for its waist; right on the 12 subjects of the
// calibration table, told their clothing; a cue, not a measurement, so the
// report says it was estimated).
double sex_cost(double user_hips_m, double user_waist_m, const TorsoBreadths& t) {
  if (!(user_hips_m > 0 && user_waist_m > 0 && t.hips_m > 0 && t.waist_m > 0)) return 0.0;
  return std::pow(std::log((user_hips_m / user_waist_m) / (t.hips_m / t.waist_m)), 2);
}

/// Vertical extent of the bones from the foot to the head in the rest pose, per bone: how much
/// one unit of each bone's length adds to the stature (rest directions are fixed).
std::array<double, core::kJointCount> vertical_share(const track::SkeletonModel& s) {
  std::array<double, core::kJointCount> share{};
  for (JointId j : {JointId::SpineMid, JointId::SpineShoulder, JointId::Neck, JointId::Head}) {
    share[core::index(j)] = std::abs(s.rest_dir[core::index(j)].y());
  }
  return share;
}

}  // namespace

std::optional<std::pair<double, double>> clothing_allowance(const std::string& clothing) {
  if (clothing == "tight") return std::pair{0.003, 0.004};
  if (clothing == "normal") return std::pair{0.010, 0.014};
  if (clothing == "loose") return std::pair{0.035, 0.038};
  return std::nullopt;
}

LimbFit fit_limbs(anatomy::AnatomyModel& model, const BodySize& size, const CalibrationOptions& o) {
  LimbFit fit;
  const std::array<double, kLimbCount> allowance{o.shirt_allowance_m, 0.0, o.trousers_allowance_m,
                                                 o.trousers_allowance_m};
  for (int l = 0; l < kLimbCount; ++l) {
    fit.scale[l] = 1.0;
    fit.model_m[l] = limb_width(model, static_cast<Limb>(l));
    if (!o.fit_limb[l] || !(size.limb_width_m[l] > 0) || !(fit.model_m[l] > 0)) continue;
    fit.silhouette_m[l] = size.limb_width_m[l] - 2 * allowance[l];
    fit.scale[l] = std::clamp(fit.silhouette_m[l] / fit.model_m[l], 0.75, 1.35);
  }
  scale_limbs(model, fit.scale);
  return fit;
}

Result<Calibration> calibrate_body(io::FrameSource& source, const core::BodyStream& stream, std::uint64_t body_id,
                                   const CalibrationOptions& o, const StageProgress& progress) {
  auto report = [&](const std::string& stage, double f) {
    if (progress) progress(stage, f);
  };
  Calibration c;
  c.body_id = body_id;
  const std::string& src = stream.source.empty() ? source.info().source : stream.source;

  // ── 1. The calibration poses ────────────────────────────────────────────────────────────
  auto t0 = std::chrono::steady_clock::now();
  report("poses", 0);
  c.poses = detect_poses(stream, body_id, o.poses);
  c.stage_s.emplace_back("poses", seconds_since(t0));
  if (const auto problems = c.poses.problems(); !problems.empty() && o.require_poses) {
    std::string msg = src + ": the calibration needs the T-pose, the elbow flexion and each knee flexion, held still;";
    for (std::size_t i = 0; i < problems.size(); ++i) msg += (i ? "; " : " ") + problems[i];
    return make_error(msg);
  }
  if (!c.poses.found(CalibrationPose::TPose)) return make_error(src, ": no T-pose was held (the widths are measured in it)");

  // ── 2. The bones that turn: sphere fits ─────────────────────────────────────────────────
  t0 = std::chrono::steady_clock::now();
  report("bones", 0);
  BodySize& size = c.size;
  std::array<BoneFit, core::kJointCount> fits{};
  for (const core::Bone& bone : core::bones()) {
    const int j = core::index(bone.child);
    // Mirrors are fitted together: the left side's fit serves the right.
    if (core::mirror(bone.child) != bone.child && fits[core::index(core::mirror(bone.child))].samples > 0) {
      fits[j] = fits[core::index(core::mirror(bone.child))];
      continue;
    }
    fits[j] = fit_bone(stream, body_id, bone, {}, o.bones);
  }
  size.fit = fits;
  c.stage_s.emplace_back("bones", seconds_since(t0));

  // ── 3. The silhouette in the T-pose: height and breadths ────────────────────────────────
  t0 = std::chrono::steady_clock::now();
  const io::SourceInfo& info = source.info();
  if (!info.has_depth || !info.has_body_index) {
    return make_error(info.source, ": no ", info.has_depth ? "body index" : "depth",
                      " images: the calibration measures the user's silhouette (a recording of a Kinect or of the "
                      "virtual Kinect has them)");
  }
  if (Status s = source.rewind(); !s) return s.error();
  std::vector<double> heights, chests, waists, hips;
  std::size_t longest_first = 0, longest_last = 0;
  for (const auto& h : c.poses.holds) {
    if (h.pose == CalibrationPose::TPose && h.last - h.first >= longest_last - longest_first) {
      longest_first = h.first;
      longest_last = h.last;
    }
  }
  const std::size_t target_key = (longest_first + longest_last) / 2;
  std::string last_problem;
  int out_of_view = 0;
  std::array<std::vector<double>, kLimbCount> limb_widths;
  core::SensorFrame frame;
  const std::size_t n = stream.frames.size();
  // Frames after the last T-pose are not needed: stop there (long recordings decode less).
  std::size_t last_tpose = 0;
  for (const auto& h : c.poses.holds) {
    if (h.pose == CalibrationPose::TPose) last_tpose = std::max(last_tpose, h.last);
  }
  for (std::size_t i = 0; i < n && i <= last_tpose; ++i) {
    auto more = source.next(frame);
    if (!more) return more.error();
    if (!*more) break;
    if (i % 20 == 0) report("silhouette", static_cast<double>(i) / static_cast<double>(last_tpose + 1));
    if (c.poses.pose_of_frame[i] != static_cast<int>(CalibrationPose::TPose)) continue;
    const auto& bodies = frame.bodies.bodies;
    for (std::size_t k = 0; k < bodies.size(); ++k) {
      if (bodies[k].id != body_id || k >= frame.body_slot.size()) continue;
      auto sample = measure_silhouette(frame, bodies[k], frame.body_slot[k], info.depth_camera, o.silhouette);
      if (!sample) {
        last_problem = sample.error().message;
        if (last_problem.find("out of view") != std::string::npos) ++out_of_view;
        continue;
      }
      for (const auto& kp : sample->key_points) {
        if (!kp.reliable || !(kp.width_m > 0)) continue;
        for (int l = 0; l < kLimbCount; ++l) {
          const auto [a, b] = limb_link(static_cast<Limb>(l));
          const std::string right = std::string(core::joint_name(a)) + "-" + std::string(core::joint_name(b));
          const std::string left =
              std::string(core::joint_name(core::mirror(a))) + "-" + std::string(core::joint_name(core::mirror(b)));
          if (kp.link == right || kp.link == left) limb_widths[l].push_back(kp.width_m);
        }
      }
      heights.push_back(sample->height_m);
      chests.push_back(sample->chest_m);
      waists.push_back(sample->waist_m);
      hips.push_back(sample->hips_m);
      if (i == target_key || c.key_sample.key_points.empty()) {
        c.key_sample = *sample;
        c.key_body_index = frame.body_index;
        c.key_depth = frame.depth;
        c.key_slot = frame.body_slot[k];
        c.key_body = bodies[k];
        c.key_frame = i;
      }
      ++size.silhouette_frames;
    }
  }
  c.stage_s.emplace_back("silhouette", seconds_since(t0));
  if (size.silhouette_frames == 0) {
    return make_error(src, ": no T-pose frame could be measured",
                      out_of_view > 0 ? " (the user is half out of view in " + std::to_string(out_of_view) + " of them)"
                                      : std::string(),
                      last_problem.empty() ? std::string() : "; " + last_problem);
  }
  size.stature_silhouette_m = median_positive(heights);
  for (int l = 0; l < kLimbCount; ++l) {
    size.limb_width_samples[l] = static_cast<int>(limb_widths[l].size());
    // Fewer than a second's worth of frames is not a measurement (a thigh scan mostly runs
    // into the other thigh).
    size.limb_width_m[l] = limb_widths[l].size() >= 30 ? median_positive(limb_widths[l]) : 0.0;
  }
  size.chest_m = median_positive(chests);
  size.waist_m = median_positive(waists);
  size.hips_m = median_positive(hips);
  if (!(size.stature_silhouette_m > 1.0 && size.stature_silhouette_m < 2.4)) {
    return make_error(src, ": the silhouette's height is ", size.stature_silhouette_m,
                      " m: not a standing person in full view");
  }

  // ── 4. The template for this stature, scaled by the widths ─────────────────────────────
  t0 = std::chrono::steady_clock::now();
  report("template", 0);
  const double H = size.stature_silhouette_m;
  size.stature_m = H;
  struct Choice {
    anatomy::Sex sex;
    double g;
    TorsoBreadths tb;
  };
  // The silhouette shows the clothes: their allowance (per side) comes off each breadth first.
  const double waist_bare = size.waist_m - 2 * o.shirt_allowance_m, hips_bare = size.hips_m - 2 * o.trousers_allowance_m;
  std::vector<Choice> choices;
  for (anatomy::Sex sex : {anatomy::Sex::Female, anatomy::Sex::Male}) {
    if (o.sex && *o.sex != sex) continue;
    anatomy::BodyParameters tb;
    tb.sex = sex;
    tb.stature_m = H;
    anatomy::GenerateOptions go;
    go.detail = anatomy::Detail::Light;
    go.systems = {true, false, false, false};  // skin only
    go.rig = false;
    auto tmpl = anatomy::generate_anatomy(tb, go);
    if (!tmpl) return make_error("the template: ", tmpl.error().message);
    Choice ch{sex, 1, torso_breadths(*tmpl)};
    // The girth: the smaller of the waist's and the hips' ratios to the template's. A bulge (a
    // loose shirt's folds, a fat deposit) only widens a breadth, so the smaller is the cleaner
    // (measured on 12 subjects: waist alone 6.8 % off, hips alone 5.1 %, the smaller 3.3 %).
    // The hip breadth is not used for the hip joints: it was worse than the template's there
    // (docs/BENCHMARKS.md, "Calibration").
    double g = 0;
    if (ch.tb.waist_m > 0 && size.waist_m > 0) g = waist_bare / ch.tb.waist_m;
    if (ch.tb.hips_m > 0 && size.hips_m > 0) g = g > 0 ? std::min(g, hips_bare / ch.tb.hips_m) : hips_bare / ch.tb.hips_m;
    if (g > 0) ch.g = std::clamp(g, 0.8, 1.4);
    choices.push_back(ch);
  }
  const Choice* best = &choices.front();
  for (const auto& ch : choices) {
    if (sex_cost(hips_bare, waist_bare, ch.tb) < sex_cost(hips_bare, waist_bare, best->tb)) best = &ch;
  }
  size.sex_estimated = !o.sex.has_value();
  size.template_breadths = best->tb;
  anatomy::BodyParameters& body = size.body;
  body.sex = best->sex;
  body.stature_m = H;
  body.girth = best->g;
  // The shoulder and hip widths stay the template's (1): see the girth's note above.
  body.shoulder_width = body.hip_width = 1.0;
  if (size.waist_m <= 0 || size.chest_m <= 0 || size.hips_m <= 0) {
    size.notes.push_back("a torso breadth could not be measured: the template's is used");
  }

  // The skeleton: the template's, each limb bone's length the fit and the template's weighed by
  // their uncertainties (the template's: the between-person spread of segment proportions,
  // anchors.md §5, 3–7 %; the fit's: its posterior SD, large for a bone that did not turn).
  // The hand's three bones share one factor (the template scales them together); the spine
  // takes what the stature leaves; the girdles are the template's, scaled by the widths.
  track::SkeletonModel s = anatomy::skeleton_for(body);
  const track::SkeletonModel t = s;
  size.source.fill(LengthSource::Template);
  auto is_hand = [](JointId j) {
    return j == JointId::HandLeft || j == JointId::HandTipLeft || j == JointId::ThumbLeft || j == JointId::HandRight ||
           j == JointId::HandTipRight || j == JointId::ThumbRight;
  };
  double hand_num = 0, hand_den = 0;
  for (const core::Bone& bone : core::bones()) {
    const int j = core::index(bone.child);
    BoneFit& f = size.fit[j];
    const bool girdle_or_spine = bone.parent == JointId::SpineBase || bone.parent == JointId::SpineShoulder ||
                                 bone.parent == JointId::SpineMid || bone.child == JointId::Head;
    if (girdle_or_spine || f.samples < o.bones.min_samples || !(f.sd_m > 0)) continue;
    const double var_t = std::pow(o.template_cv * t.length_m[j], 2), var_f = f.sd_m * f.sd_m;
    f.weight = var_t / (var_t + var_f);
    if (is_hand(bone.child)) {
      // One factor for the hand: the fits' ratios to the template, inverse-variance weighted.
      const double w = 1.0 / (var_f / (t.length_m[j] * t.length_m[j]));
      hand_num += w * f.length_m / t.length_m[j];
      hand_den += w;
      continue;
    }
    s.length_m[j] = f.weight * f.length_m + (1.0 - f.weight) * t.length_m[j];
    if (f.weight >= 0.5) size.source[j] = LengthSource::SphereFit;
  }
  if (hand_den > 0) {
    const double var_k = 1.0 / hand_den, var_t = o.template_cv * o.template_cv;
    const double w = var_t / (var_t + var_k);
    const double k = w * (hand_num / hand_den) + (1.0 - w);
    for (JointId j : {JointId::HandLeft, JointId::HandTipLeft, JointId::ThumbLeft, JointId::HandRight,
                      JointId::HandTipRight, JointId::ThumbRight}) {
      s.length_m[core::index(j)] = k * t.length_m[core::index(j)];
      size.fit[core::index(j)].weight = w;
      if (w >= 0.5) size.source[core::index(j)] = LengthSource::SphereFit;
    }
  }
  // The stature ties the vertical chain together: the trunk, the neck and head, the thigh, the
  // shank and the foot's rise add up to 0.922 H at rest. Each group's length so far has a
  // variance (the template's spread, or the blended fit's); the measured stature corrects them
  // by the linear-Gaussian update under that constraint, each in proportion to its variance
  // (so a fitted forearm-like bone hardly moves, the unobserved trunk takes most).
  {
    struct Group {
      std::vector<JointId> bones;
      double share = 1.0;  // vertical extent per unit length (rest directions)
      double var = 0.0;    // of the group's summed length, m²
    };
    auto sum = [&](const std::vector<JointId>& js) {
      double x = 0;
      for (JointId j : js) x += s.length_m[core::index(j)];
      return x;
    };
    auto blended_var = [&](JointId j) {
      const int i = core::index(j);
      const double var_t = std::pow(o.template_cv * t.length_m[i], 2);
      const BoneFit& f = size.fit[i];
      if (f.weight <= 0 || !(f.sd_m > 0)) return var_t;
      return 1.0 / (1.0 / var_t + 1.0 / (f.sd_m * f.sd_m));
    };
    const auto share = vertical_share(s);
    std::vector<Group> groups = {
        {{JointId::SpineMid, JointId::SpineShoulder}, share[core::index(JointId::SpineMid)],
         std::pow(o.trunk_cv * sum({JointId::SpineMid, JointId::SpineShoulder}), 2)},
        {{JointId::Neck, JointId::Head}, share[core::index(JointId::Neck)],
         std::pow(o.template_cv * sum({JointId::Neck, JointId::Head}), 2)},
        {{JointId::KneeLeft}, 1.0, blended_var(JointId::KneeLeft)},
        {{JointId::AnkleLeft}, 1.0, blended_var(JointId::AnkleLeft)},
        {{JointId::FootLeft}, std::abs(s.rest_dir[core::index(JointId::FootLeft)].y()), blended_var(JointId::FootLeft)},
    };
    const double k = 0.936 - 0.014;  // vertical chain per unit of stature
    const double residual = k * (H - anatomy::stature_of(s));
    double S = std::pow(k * o.stature_sd_fraction * H, 2);
    for (const auto& g : groups) S += g.share * g.share * g.var;
    for (const auto& g : groups) {
      const double total = sum(g.bones);
      const double change = g.var * g.share * residual / S;
      for (JointId j : g.bones) {
        const double f = 1.0 + change / total;
        s.length_m[core::index(j)] *= f;
        s.length_m[core::index(core::mirror(j))] = s.length_m[core::index(j)];
      }
    }
    for (JointId j : {JointId::SpineMid, JointId::SpineShoulder}) size.source[core::index(j)] = LengthSource::Stature;
  }
  size.skeleton = s;
  size.skeleton.frames_used = static_cast<int>(stream.frames.size());
  size.stature_m = anatomy::stature_of(s);
  track::Pose rest;
  const core::JointPositions p = track::forward_kinematics(rest, s);
  size.shoulder_width_m = (p[core::index(JointId::ShoulderLeft)] - p[core::index(JointId::ShoulderRight)]).norm();
  size.hip_width_m = (p[core::index(JointId::HipLeft)] - p[core::index(JointId::HipRight)]).norm();
  c.stage_s.emplace_back("template", seconds_since(t0));
  report("template", 1);
  return c;
}

}  // namespace anatomirror::calibrate
