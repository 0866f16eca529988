// anatomirror_preview: a developer's CPU preview of the generated anatomy. Renders orthographic
// front, side and back plates (z-buffered, flat shaded) to PNG, without a GL context, and prints
// the structure and vertex counts and the generation time. Not part of the user CLI.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "anatomirror/anatomy/generate.hpp"

using namespace anatomirror;
using anatomy::System;

namespace {

cv::Vec3f colour_of(const anatomy::Structure& s, std::size_t index) {
  switch (s.system) {
    case System::Bone: return {0.80f, 0.88f, 0.93f};   // BGR ivory
    case System::Muscle: return {0.25f, 0.25f, 0.80f};
    case System::Skin: return {0.62f, 0.74f, 0.90f};
    case System::Organ: {
      const float h = static_cast<float>((index * 37) % 180);
      cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(h, 140, 220)), bgr;
      cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
      const auto c = bgr.at<cv::Vec3b>(0, 0);
      return {c[0] / 255.f, c[1] / 255.f, c[2] / 255.f};
    }
  }
  return {1, 1, 1};
}

// view: 0 front (from −z), 1 right side (from +x), 2 back (from +z)
cv::Mat plate(const anatomy::AnatomyModel& m, int view, double x0, double x1, double y0, double y1, int height) {
  const double scale = height / (y1 - y0);
  const int width = static_cast<int>(std::ceil((x1 - x0) * scale));
  cv::Mat img(height, width, CV_8UC3, cv::Scalar(40, 40, 40));
  std::vector<float> zbuf(static_cast<std::size_t>(width) * height, std::numeric_limits<float>::infinity());
  auto to_view = [&](const Eigen::Vector3f& p) -> Eigen::Vector3f {  // (u, v, depth), depth: smaller is nearer
    float a, d;
    if (view == 0) { a = -p.x(); d = p.z(); }
    else if (view == 1) { a = -p.z(); d = -p.x(); }
    else { a = p.x(); d = -p.z(); }
    return {static_cast<float>((a - x0) * scale), static_cast<float>((y1 - p.y()) * scale), d};
  };
  auto view_normal = [&](const Eigen::Vector3f& n) -> Eigen::Vector3f {  // into view axes (right, up, toward viewer)
    if (view == 0) return {-n.x(), n.y(), -n.z()};
    if (view == 1) return {-n.z(), n.y(), n.x()};
    return {n.x(), n.y(), n.z()};
  };
  const Eigen::Vector3f L = Eigen::Vector3f(0.3f, 0.5f, 1.0f).normalized();  // light, view axes
  for (std::size_t si = 0; si < m.structures.size(); ++si) {
    const auto& s = m.structures[si];
    const cv::Vec3f base = colour_of(s, si);
    for (const auto& t : s.mesh.triangles) {
      Eigen::Vector3f a = to_view(s.mesh.positions[t[0]]), b = to_view(s.mesh.positions[t[1]]),
                      c = to_view(s.mesh.positions[t[2]]);
      const Eigen::Vector3f n = view_normal((s.mesh.positions[t[1]] - s.mesh.positions[t[0]])
                                                .cross(s.mesh.positions[t[2]] - s.mesh.positions[t[0]])
                                                .normalized());
      const float shade = 0.25f + 0.75f * std::max(0.0f, n.dot(L));
      const int minx = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
      const int maxx = std::min(width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
      const int miny = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
      const int maxy = std::min(height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
      const float area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
      if (std::abs(area) < 1e-9f) continue;
      for (int y = miny; y <= maxy; ++y) {
        for (int x = minx; x <= maxx; ++x) {
          const float px = x + 0.5f, py = y + 0.5f;
          const float w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) / area;
          const float w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) / area;
          const float w2 = 1 - w0 - w1;
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          const float z = w0 * a.z() + w1 * b.z() + w2 * c.z();
          float& zb = zbuf[static_cast<std::size_t>(y) * width + x];
          if (z >= zb) continue;
          zb = z;
          img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>(255 * base[0] * shade),
                                              static_cast<uchar>(255 * base[1] * shade),
                                              static_cast<uchar>(255 * base[2] * shade));
        }
      }
    }
  }
  return img;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"anatomirror_preview: CPU front/side/back plates of the generated anatomy (developer tool)"};
  std::string systems = "all", sex = "m", out = "/tmp/anatomy_preview", detail = "standard", only;
  double stature = 1.75, ymin = -1, ymax = -1, halfwidth = -1;
  int height = 900;
  app.add_option("--systems", systems, "skin,bone,muscle,organ or all");
  app.add_option("--sex", sex, "f or m");
  app.add_option("--stature", stature, "m");
  app.add_option("--detail", detail, "light or standard");
  app.add_option("--out", out, "output prefix: PREFIX_front.png, _side.png, _back.png");
  app.add_option("--ymin", ymin, "lowest height shown, m (zoom)");
  app.add_option("--ymax", ymax, "highest height shown, m (zoom)");
  app.add_option("--halfwidth", halfwidth, "half width shown, m (zoom)");
  app.add_option("--height", height, "image height, px");
  app.add_option("--only", only, "show only structures whose name contains this text");
  CLI11_PARSE(app, argc, argv);

  anatomy::BodyParameters body;
  body.sex = anatomy::parse_sex(sex).value_or(anatomy::Sex::Male);
  body.stature_m = stature;
  anatomy::GenerateOptions options;
  options.detail = detail == "light" ? anatomy::Detail::Light : anatomy::Detail::Standard;
  auto mask = anatomy::parse_system_list(systems);
  if (!mask) {
    std::fprintf(stderr, "%s\n", mask.error().message.c_str());
    return 2;
  }
  options.systems = *mask;
  const auto t0 = std::chrono::steady_clock::now();
  auto model = anatomy::generate_anatomy(body, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!model) {
    std::fprintf(stderr, "%s\n", model.error().message.c_str());
    return 1;
  }
  if (!only.empty()) {
    std::erase_if(model->structures, [&](const anatomy::Structure& s) { return s.name.find(only) == std::string::npos; });
  }
  std::size_t per_system_v[4] = {}, per_system_t[4] = {}, per_system_n[4] = {};
  for (const auto& s : model->structures) {
    const int k = static_cast<int>(s.system);
    per_system_v[k] += s.mesh.positions.size();
    per_system_t[k] += s.mesh.triangles.size();
    ++per_system_n[k];
  }
  std::printf("generated in %.2f s: %zu structures, %zu vertices, %zu triangles\n", seconds, model->structures.size(),
              model->vertex_count(), model->triangle_count());
  for (int k = 0; k < 4; ++k) {
    std::printf("  %-6s %4zu structures %7zu vertices %7zu triangles\n",
                std::string(anatomy::name(static_cast<System>(k))).c_str(), per_system_n[k], per_system_v[k],
                per_system_t[k]);
  }
  const double top = ymax > 0 ? ymax : stature * 1.02;
  const double bottom = ymin >= 0 ? ymin : -0.01;
  const double half = halfwidth > 0 ? halfwidth : 0.5 * (top - bottom) * 0.55;
  const char* names[3] = {"front", "side", "back"};
  for (int v = 0; v < 3; ++v) {
    cv::Mat img = plate(*model, v, -half, half, bottom, top, height);
    const std::string path = out + "_" + names[v] + ".png";
    cv::imwrite(path, img);
    std::printf("wrote %s\n", path.c_str());
  }
  return 0;
}
