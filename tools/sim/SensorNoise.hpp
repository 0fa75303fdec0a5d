#pragma once
/// Depth and colour sensor models applied to rendered images: what a Kinect v1 (structured light) or a
/// RealSense D4xx (active stereo) would report for a perfect rendering. Every random number comes from the
/// caller's Rng, so the same Rng state gives byte-identical images. Constants and their sources are listed in
/// SensorNoise.cpp.

#include <string>

#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "tools/sim/Random.hpp"

namespace keyshape::sim {

/// Which sensor to imitate: kNone (perfect), kKinect (Kinect v1 structured light), kRealsense (D4xx active stereo).
enum class NoiseModel { kNone, kKinect, kRealsense };

/// "none", "kinect" or "realsense"; anything else throws std::invalid_argument listing the choices.
NoiseModel ParseNoiseModel(const std::string& name);
/// The name ParseNoiseModel accepts for `model`.
std::string NoiseModelName(NoiseModel model);

/// Kinect v1 axial depth std (m) at depth z for 10°–60° incidence, disparity steps included:
/// 0.0012 + 0.0019 (z − 0.4)² (Nguyen, Izadi, Lovell 2012).
double KinectAxialSigma(double depth_m);
/// RealSense D4xx axial depth std (m) at depth z: z² · 0.08 px / (fx_px · 0.050 m), the stereo RMS error with
/// D435's baseline and Intel's typical subpixel error; fx_px is the image's focal length (default: CameraIntrinsics{}).
double RealsenseAxialSigma(double depth_m, double fx_px = CameraIntrinsics{}.fx_px);

/// The depth image (CV_32FC1, metres along z, 0 = no reading) the sensor would report for a rendered one.
/// depth_m: CV_32FC1, 0 where no surface; normals_camera: CV_32FC3 unit normals in the camera frame, zero where no
/// surface; both of camera's width x height, else std::invalid_argument. kNone: an unchanged copy. kKinect: range
/// 0.4–4.5 m, lateral jitter, axial noise and 1/8 px disparity steps (together KinectAxialSigma, once stored in
/// 1 mm steps), projector shadows, edge and grazing dropouts. kRealsense: range 0.2–6 m, axial noise
/// (RealsenseAxialSigma, once stored in 1 mm steps), the right imager's occlusions and invalid left band, speckle
/// holes over 1–2 % of the image (1.5 % nominal), grazing dropouts, flying pixels at depth edges.
cv::Mat ApplyDepthNoise(NoiseModel model, const cv::Mat& depth_m, const cv::Mat& normals_camera,
                        const CameraIntrinsics& camera, Rng& rng);
/// Sensor noise and quantisation on colour: CV_8UC3 in and out (else std::invalid_argument), Gaussian per channel
/// (std 2 levels for kKinect, 1.5 for kRealsense) rounded and clamped to 8 bits; kNone: an unchanged copy.
cv::Mat ApplyColorNoise(NoiseModel model, const cv::Mat& color_bgr, Rng& rng);

}  // namespace keyshape::sim
