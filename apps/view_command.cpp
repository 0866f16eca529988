// `anatomirror view INPUT|MODEL`: the live window (GLFW + Dear ImGui). Plays a recording with
// the anatomy overlay (tracked, fitted to the user's bone lengths, skinned on the GPU), or shows
// a model in its bind pose with an orbit camera. Toggle systems, opacity, skinning and mirror;
// click a structure to see its name and system; the frame rate is shown. `--screenshot` saves
// the whole window (with the UI) after a few frames and exits: used under xvfb-run.
#define GL_GLEXT_PROTOTYPES
#include <GL/gl.h>
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "anatomirror/anatomy/generate.hpp"
#include "anatomirror/anatomy/gltf.hpp"
#include "anatomirror/render/anatomy_renderer.hpp"
#include "anatomirror/render/gl_context.hpp"
#include "anatomirror/track/tracker.hpp"
#include "commands.hpp"
#include "tracked_take.hpp"

namespace anatomirror::apps {
namespace {

namespace fs = std::filesystem;

struct ViewArgs {
  std::string input;
  std::string sex = "m";
  std::string detail = "standard";
  int width = 1280, height = 720;
  std::string screenshot;
  int frames = 30;
};

/// An orbit camera around `target` (frame D = A for a model in its bind pose): yaw about +y,
/// pitch about the camera's x, at `distance` m; image axes as the Kinect's (u grows with +x).
core::CameraModel orbit_camera(int w, int h, const Eigen::Vector3d& target, double yaw, double pitch,
                               double distance) {
  core::CameraModel c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = 0.9 * h;
  c.cx = 0.5 * w - 0.5;
  c.cy = 0.5 * h - 0.5;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX())).toRotationMatrix();
  const Eigen::Vector3d eye = target + R * Eigen::Vector3d(0, 0, -distance);
  c.R_KD = R.transpose();
  c.t_KD = -c.R_KD * eye;
  return c;
}

int run_view(const ViewArgs& a) {
  auto fail = [](const std::string& msg) {
    std::cerr << "anatomirror view: error: " << msg << "\n";
    return 1;
  };
  auto sex = anatomy::parse_sex(a.sex);
  if (!sex) return fail("--sex '" + a.sex + "' (expected f or m)");
  if (a.width < 64 || a.height < 64 || a.width > 7680 || a.height > 4320) {
    return fail("--width/--height must be within 64x64 .. 7680x4320");
  }
  if (a.frames < 1) return fail("--frames must be at least 1");

  // What to show: a model file, the generic model, or a recording (tracked + fitted model).
  anatomy::AnatomyModel model;
  TrackedTake take;  // empty for a model
  const std::vector<track::TrackedFrame>& tracked = take.frames;
  double fps = 30;
  const std::string ext = fs::path(a.input).extension().string();
  anatomy::BodyParameters body;
  body.sex = *sex;
  anatomy::GenerateOptions go;
  go.detail = a.detail == "light" ? anatomy::Detail::Light : anatomy::Detail::Standard;
  if (ext == ".glb" || ext == ".gltf") {
    auto m = anatomy::read_gltf(a.input);
    if (!m) return fail(m.error().message);
    model = std::move(*m);
  } else if (a.input == "generic") {
    auto m = anatomy::generate_anatomy(body, go);
    if (!m) return fail(m.error().message);
    model = std::move(*m);
  } else {
    auto tracked = track_take(a.input, track::TrackerOptions{});
    if (!tracked) return fail(tracked.error().message);
    take = std::move(*tracked);
    fps = take.input.nominal_fps > 0 ? take.input.nominal_fps : 30.0;
    auto m = anatomy::generate_anatomy(body, go, take.skeleton);
    if (!m) return fail(m.error().message);
    model = std::move(*m);
  }

  auto context = render::GlContext::create_window(a.width, a.height, "anatomirror view: " + a.input);
  if (!context) return fail(context.error().message + " (no display? run under xvfb-run for a virtual one)");
  GLFWwindow* window = (*context)->window();
  int fb_w = 0, fb_h = 0;
  glfwGetFramebufferSize(window, &fb_w, &fb_h);
  auto renderer = render::AnatomyRenderer::create(model, fb_w, fb_h);
  if (!renderer) return fail(renderer.error().message);

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini next to the user's files
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330");

  render::RenderSettings settings;
  const auto base_colours = settings.colours;
  float opacity = 1.0f;
  bool dqs = true, show_skeleton = !tracked.empty(), playing = true, camera_view = !tracked.empty();
  double yaw = 0, pitch = 0.1, distance = 2.6 * std::max(1.0, model.stature_m / 1.75);
  const Eigen::Vector3d centre(0, 0.5 * model.stature_m, 0);
  double frame_clock = 0;
  int frame_index = 0;
  int picked = -1;
  int rendered = 0;
  bool dragging = false;
  double last_x = 0, last_y = 0;
  auto t_last = std::chrono::steady_clock::now();
  const track::Pose bind = model.bind_pose;

  while (!glfwWindowShouldClose(window)) {
    glfwPollEvents();
    const auto now = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(now - t_last).count();
    t_last = now;

    // Pose: the current tracked frame, or the bind pose.
    const track::TrackedBody* tb = nullptr;
    if (!tracked.empty()) {
      if (playing) frame_clock += dt;
      frame_index = static_cast<int>(frame_clock * fps) % static_cast<int>(tracked.size());
      tb = take.main_body(static_cast<std::size_t>(frame_index));
    }
    renderer->set_pose(anatomy::skinning_transforms(model, tb ? tb->pose : bind));

    glfwGetFramebufferSize(window, &fb_w, &fb_h);
    const int W = renderer->width(), H = renderer->height();
    if (camera_view && !tracked.empty()) {
      settings.camera = render::scale_camera(core::kinect_v2_color(), W, H);
    } else {
      // Orbit around the body: in the recording's camera space the body stands at its root.
      Eigen::Vector3d target = centre;
      if (tb) target = tb->pose.p_root;
      settings.camera = orbit_camera(W, H, target, yaw, pitch, distance);
    }
    settings.skinning = dqs ? anatomy::Skinning::DualQuaternion : anatomy::Skinning::Linear;
    for (int k = 0; k < anatomy::kSystemCount; ++k) settings.colours[k][3] = base_colours[k][3] * opacity;
    if (auto s = renderer->render(settings); !s) return fail(s.error().message);
    if (show_skeleton && tb) (void)renderer->draw_skeleton(core::positions_of(tb->body));

    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glViewport(0, 0, fb_w, fb_h);
    glClearColor(0.12f, 0.13f, 0.15f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    if (auto s = renderer->blit_to_window(fb_w, fb_h); !s) return fail(s.error().message);

    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImGuiIO& io = ImGui::GetIO();
    // Orbit with the left mouse button drag; click to pick.
    if (!io.WantCaptureMouse) {
      double mx, my;
      glfwGetCursorPos(window, &mx, &my);
      if (ImGui::IsMouseClicked(ImGuiMouseButton_Left)) {
        dragging = true;
        last_x = mx;
        last_y = my;
        int ww, wh;
        glfwGetWindowSize(window, &ww, &wh);
        const int u = static_cast<int>(mx * W / std::max(1, ww));
        const int v = static_cast<int>(my * H / std::max(1, wh));
        picked = renderer->pick(u, v);
      }
      if (dragging && ImGui::IsMouseDown(ImGuiMouseButton_Left)) {
        yaw += 0.01 * (mx - last_x);
        pitch = std::clamp(pitch + 0.01 * (my - last_y), -1.4, 1.4);
        last_x = mx;
        last_y = my;
      }
      distance = std::clamp(distance * std::pow(0.9, io.MouseWheel), 0.5, 10.0);
    }
    if (!ImGui::IsMouseDown(ImGuiMouseButton_Left)) dragging = false;

    ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_Once);
    ImGui::Begin("anatomirror");
    ImGui::Text("%.1f fps (%.1f ms)  %s", io.Framerate, 1000.0f / std::max(io.Framerate, 1e-3f),
                (*context)->renderer_name().c_str());
    ImGui::Text("%zu structures, %zu vertices, %zu triangles", model.structures.size(), model.vertex_count(),
                model.triangle_count());
    ImGui::Separator();
    ImGui::Text("Systems");
    for (int k = 0; k < anatomy::kSystemCount; ++k) {
      bool on = settings.systems[k];
      ImGui::SameLine();
      if (ImGui::Checkbox(std::string(anatomy::name(static_cast<anatomy::System>(k))).c_str(), &on)) {
        settings.systems[k] = on;
      }
    }
    ImGui::SliderFloat("opacity", &opacity, 0.05f, 1.0f);
    ImGui::Checkbox("dual-quaternion skinning", &dqs);
    ImGui::SameLine();
    ImGui::Checkbox("mirror", &settings.mirror);
    if (!tracked.empty()) {
      ImGui::Checkbox("skeleton", &show_skeleton);
      ImGui::SameLine();
      ImGui::Checkbox("camera view", &camera_view);
      ImGui::SameLine();
      ImGui::Checkbox("play", &playing);
      int f = frame_index;
      if (ImGui::SliderInt("frame", &f, 0, static_cast<int>(tracked.size()) - 1)) frame_clock = f / fps;
      ImGui::Text("%s", tb ? "body tracked" : "no body in this frame");
    } else {
      ImGui::Text("drag: orbit, wheel: zoom");
    }
    ImGui::Separator();
    if (picked >= 0 && picked < static_cast<int>(model.structures.size())) {
      const auto& s = model.structures[picked];
      ImGui::Text("picked: %s", s.name.c_str());
      ImGui::Text("system %s, side %s, region %s", std::string(anatomy::name(s.system)).c_str(),
                  std::string(anatomy::name(s.side)).c_str(), std::string(anatomy::name(s.region)).c_str());
    } else {
      ImGui::Text("click a structure to see its name");
    }
    ImGui::End();
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    ++rendered;

    if (!a.screenshot.empty() && rendered >= a.frames) {
      cv::Mat rgba(fb_h, fb_w, CV_8UC4);
      glPixelStorei(GL_PACK_ALIGNMENT, 1);
      glReadPixels(0, 0, fb_w, fb_h, GL_BGRA, GL_UNSIGNED_BYTE, rgba.data);
      cv::Mat flipped;
      cv::flip(rgba, flipped, 0);
      if (!cv::imwrite(a.screenshot, flipped)) return fail(a.screenshot + ": cannot write the screenshot");
      std::cout << "wrote " << fs::absolute(a.screenshot).string() << " after " << rendered << " frames ("
                << io.Framerate << " fps)\n";
      glfwSetWindowShouldClose(window, GLFW_TRUE);
    }
    glfwSwapBuffers(window);
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  return 0;
}

}  // namespace

void register_view(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ViewArgs>();
  CLI::App* cmd = app.add_subcommand(
      "view", "A window (GLFW + Dear ImGui) that plays a recording with the overlay, or shows a model");
  cmd->add_option("input", args->input,
                  "recording (folder, .skeleton, .bvh, .csv, 'builtin'), a model (.glb/.gltf) or 'generic'")
      ->required();
  cmd->add_option("--sex", args->sex, "sex of the generic model: f or m")->capture_default_str();
  cmd->add_option("--detail", args->detail, "generic model detail: standard or light")->capture_default_str();
  cmd->add_option("--width", args->width, "window width, px")->capture_default_str();
  cmd->add_option("--height", args->height, "window height, px")->capture_default_str();
  cmd->add_option("--screenshot", args->screenshot, "save the window to this PNG after --frames frames and exit");
  cmd->add_option("--frames", args->frames, "frames before the screenshot")->capture_default_str();
  cmd->callback([args, exit_code] { *exit_code = run_view(*args); });
}

}  // namespace anatomirror::apps
