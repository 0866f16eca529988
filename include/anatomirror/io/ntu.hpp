#pragma once
/// \file
/// NTU RGB+D beyond the skeleton: the SDK's own pixels of every joint, the per-file depth and
/// colour cameras fitted to them (io/camera_fit.hpp), and the RGB video that goes with a file.
///
/// Every Kinect v2 has its own factory calibration and NTU used several, so one fixed model
/// misses the files' colour pixels by about 16 px (median; docs/BENCHMARKS.md, "NTU colour
/// cameras"); a pinhole + extrinsics fitted to each file's joints lands within a pixel.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "anatomirror/core/body.hpp"
#include "anatomirror/core/camera.hpp"
#include "anatomirror/core/result.hpp"
#include "anatomirror/io/camera_fit.hpp"
#include "anatomirror/io/frame_source.hpp"

namespace anatomirror::io {

/// One joint line of an NTU file: the camera-space position and the pixels the SDK's
/// coordinate mapper gave it.
struct NtuJointPixels {
  std::int64_t frame = 0;  ///< frame index from 0
  int body = 0;            ///< body index within the frame (file order)
  core::JointId joint = core::JointId::SpineBase;
  core::TrackingState state = core::TrackingState::NotTracked;
  Eigen::Vector3d p_D = Eigen::Vector3d::Zero();        ///< m, depth camera space (x y z)
  Eigen::Vector2d uv_depth = Eigen::Vector2d::Zero();   ///< px in the 512 × 424 depth image (depthX, depthY)
  Eigen::Vector2d uv_colour = Eigen::Vector2d::Zero();  ///< px in the 1920 × 1080 colour image (colorX, colorY)
};

/// An NTU file read whole: the stream read_ntu_skeleton gives, and the pixels of every joint
/// line in file order (frames × bodies × 25).
struct NtuSkeletonFile {
  core::BodyStream stream;
  std::vector<NtuJointPixels> pixels;
};

/// read_ntu_skeleton, keeping depthX/Y and colorX/Y. Same checks and errors.
Result<NtuSkeletonFile> read_ntu_skeleton_with_pixels(const std::filesystem::path& file);

/// The colour camera assumed when a file's own cannot be fitted, and the one fits are compared
/// with: core::kinect_v2_color() with the colour camera 52 mm beside the depth camera
/// (t_KD = (0.052, 0, 0) m, cx moved to keep the default's pixels at 3 m), as the virtual
/// Kinect's colour camera (kinect/sensor.cpp).
core::CameraModel ntu_default_colour_camera();

enum class NtuImage { Depth, Colour };

/// The pairs a fit of `image`'s camera uses: Tracked and Inferred joints (the SDK maps both
/// with the same mapper); NotTracked joints are left out. Pixels off the image or zero are
/// dropped by fit_camera.
std::vector<CameraPoint> ntu_camera_points(std::span<const NtuJointPixels> pixels, NtuImage image);

/// The depth and colour cameras of one NTU file.
struct NtuCameras {
  CameraFit depth;   ///< intrinsics only (R_KD = I, t_KD = 0: D is the depth camera); fallback kinect_v2_depth()
  CameraFit colour;  ///< intrinsics and depth → colour; fallback ntu_default_colour_camera()
};

/// Fits both cameras to `pixels` (fit_camera with default options, the depth one without
/// extrinsics).
NtuCameras fit_ntu_cameras(std::span<const NtuJointPixels> pixels);

/// `<stem>_rgb.avi` beside `skeleton` (NTU's naming: S001C001P001R001A001.skeleton and
/// S001C001P001R001A001_rgb.avi), when it is there; empty otherwise. Only that folder is
/// searched: the dataset ships videos and skeletons in separate archives, so a user who keeps
/// them apart names the video explicitly.
std::filesystem::path find_ntu_video(const std::filesystem::path& skeleton);

/// An NTU file as a FrameSource: its bodies, depth_camera and colour_camera fitted to the file
/// (SourceInfo::depth_fit, colour_fit say how well), and, when `video` is not empty, colour
/// frames from that RGB video (has_colour; OpenCV's FFmpeg backend reads NTU's H.264 AVIs).
/// Skeleton frame i is video frame i, as in NTU. The video must have exactly as many frames as
/// the skeleton (a different count means they are not a pair, and is an error naming both).
/// A video whose size differs from 1920 × 1080 but keeps 16:9 scales the colour camera; another
/// aspect is an error. Errors name the file.
Result<std::unique_ptr<FrameSource>> open_ntu_with_video(const std::filesystem::path& skeleton,
                                                        const std::filesystem::path& video);

/// open_ntu_with_video(skeleton, find_ntu_video(skeleton)): what open_source does for a
/// `.skeleton`.
Result<std::unique_ptr<FrameSource>> open_ntu(const std::filesystem::path& skeleton);

}  // namespace anatomirror::io
