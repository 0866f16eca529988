#pragma once
// η (paper §5) of the rendered anatomy against the user's silhouette, per region and frame, for
// `render --eta eta.json`: the anatomy is drawn a second time, into the five region layers on
// the depth grid (512×424, the depth camera), and compared with the sensor's body index.
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "anatomirror/correct/eta.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"

namespace anatomirror::apps {

class EtaMeter {
 public:
  /// Needs the GL context current. `systems`: what the overlay shows.
  static Result<EtaMeter> create(const anatomy::AnatomyModel& model, const core::CameraModel& depth_camera,
                                 const std::array<bool, anatomy::kSystemCount>& systems, anatomy::Skinning skinning) {
    auto r = render::AnatomyRenderer::create(model, depth_camera.width, depth_camera.height);
    if (!r) return r.error();
    EtaMeter m;
    m.renderer_.emplace(std::move(*r));
    m.settings_.systems = systems;
    m.settings_.skinning = skinning;
    m.settings_.camera = depth_camera;
    m.settings_.draw_layers = true;
    m.settings_.draw_combined = false;
    m.settings_.mirror = true;
    return m;
  }

  /// One frame: the pose's skinning transforms, the sensor's body index, the user's slot.
  Status measure(const std::array<Eigen::Isometry3d, core::kJointCount>& X_DA, const core::BodyIndexImage& body_index,
                 std::uint8_t slot, double t_s) {
    renderer_->set_pose(X_DA);
    if (auto s = renderer_->render(settings_); !s) return s;
    for (int r = 0; r < anatomy::kRegionCount; ++r) {
      if (auto s = renderer_->read_layer(static_cast<anatomy::Region>(r), layers_[r]); !s) return s;
    }
    auto e = correct::measure_eta(layers_, body_index, slot);
    if (!e) return e.error();
    frames_.push_back({t_s, *e});
    return {};
  }

  std::size_t frames() const { return frames_.size(); }

  /// eta.json: per frame and region, and the means and SDs (NaN frames left out).
  nlohmann::json report() const {
    using nlohmann::json;
    auto stats = [](const std::vector<double>& v) {
      double s = 0, s2 = 0;
      int n = 0;
      for (double x : v) {
        if (!std::isfinite(x)) continue;
        s += x;
        s2 += x * x;
        ++n;
      }
      const double mean = n ? s / n : NAN;
      return std::pair{mean, n > 1 ? std::sqrt(std::max(0.0, s2 / n - mean * mean)) : NAN};
    };
    json j;
    j["what"] = "eta (paper 5): anatomy pixels inside the user's body index / anatomy pixels, per region, on the depth "
                "grid; coverage: user pixels under some anatomy / user pixels. Before any image-space correction.";
    std::vector<double> all, cov;
    json regions = json::object();
    for (int r = 0; r < anatomy::kRegionCount; ++r) {
      std::vector<double> v;
      for (const auto& f : frames_) v.push_back(f.eta.eta[r]);
      const auto [m, sd] = stats(v);
      regions[std::string(anatomy::name(static_cast<anatomy::Region>(r)))] = {{"eta_before_mean", m}, {"eta_before_std", sd}};
    }
    json per_frame = json::array();
    for (const auto& f : frames_) {
      all.push_back(f.eta.eta_all);
      cov.push_back(f.eta.coverage);
      json e = json::array();
      for (double x : f.eta.eta) e.push_back(std::isfinite(x) ? json(x) : json());
      per_frame.push_back({{"t_s", f.t_s},
                           {"eta", e},
                           {"eta_all", std::isfinite(f.eta.eta_all) ? json(f.eta.eta_all) : json()},
                           {"coverage", std::isfinite(f.eta.coverage) ? json(f.eta.coverage) : json()}});
    }
    const auto [m, sd] = stats(all);
    const auto [cm, csd] = stats(cov);
    j["eta_before_mean"] = m;
    j["eta_before_std"] = sd;
    j["coverage_mean"] = cm;
    j["coverage_std"] = csd;
    j["frames"] = frames_.size();
    j["regions"] = regions;
    j["region_names"] = json::array();
    for (int r = 0; r < anatomy::kRegionCount; ++r) j["region_names"].push_back(anatomy::name(static_cast<anatomy::Region>(r)));
    j["per_frame"] = per_frame;
    return j;
  }

 private:
  struct Frame {
    double t_s;
    correct::EtaFrame eta;
  };
  std::optional<render::AnatomyRenderer> renderer_;
  render::RenderSettings settings_;
  std::array<render::ImageRGBA8, anatomy::kRegionCount> layers_;
  std::vector<Frame> frames_;
};

}  // namespace anatomirror::apps
