#include "tools/sim/SensorNoise.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "datasets/Error.hpp"

namespace keyshape::sim {
namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

// Kinect v1. [N] Nguyen, Izadi, Lovell, "Modeling Kinect sensor noise for improved 3D reconstruction and
// tracking", 3DIMPVT 2012. [KE] Khoshelham, Elberink, "Accuracy and resolution of Kinect depth data for indoor
// mapping applications", Sensors 12(2) 2012. [KM] Konolige, Mihelich, "Technical description of Kinect
// calibration", ROS kinect_calibration notes, 2011.
constexpr double kKinectSigmaAt04M = 0.0012;     // [N] axial sigma 0.0012 + 0.0019 (z - 0.4)^2 m, 10°-60°
constexpr double kKinectSigmaQuadratic = 0.0019;
constexpr double kKinectAngleSigmaM = 0.0001;    // [N] above 60° add 0.0001 / sqrt(z) * theta^2 / (pi/2 - theta)^2
constexpr double kKinectAngleTermStartRad = 60 * kDegree;
constexpr double kKinectLateralSigmaPx = 0.8;    // [N] sigma_L = 0.8 + 0.035 theta / (pi/2 - theta) px
constexpr double kKinectLateralAnglePx = 0.035;
constexpr double kKinectMaxLateralSigmaPx = 3.0;  // cap; reached only above 88°, where the reading is dropped anyway
constexpr double kKinectBaselineM = 0.075;       // [KE, KM] IR projector to IR camera, on the camera's +x side
// [KM] disparity comes in 1/8 px steps. The grid's phase is drawn per pixel: on the device it is common to all
// pixels, so a plane at an exact depth would read a phase-dependent std (0.90-1.14 of [N]'s over 0.5-4.4 m);
// [N] measured tilted planes, across which the phase varies, so their sigma is the phase average, which the
// per-pixel phase gives on every plane. The cost: no common depth terraces on slanted surfaces.
constexpr double kKinectDisparityStepPx = 0.125;
constexpr double kKinectReferenceWidthPx = 640;  // [KM] disparity is measured on the 640-wide IR image (f ~ 580 px)
constexpr double kKinectMinDepthM = 0.4;         // range of the project's Kinect model ([KE] discuss 0.5-5 m)
constexpr double kKinectMaxDepthM = 4.5;
constexpr int kKinectEdgeBandPx = 2;             // our choice: the correlation window straddling a jump, 2 px a side
constexpr double kKinectEdgeDropout = 0.5;       // our choice: such pixels are missing half the time (ragged edges)
constexpr double kKinectColorSigma = 2.0;        // levels of 255; our choice for the Kinect's VGA Bayer sensor

// RealSense D4xx (D435-like). Intel D400 series datasheet; Grunnet-Jepsen et al., "Best-known-methods for tuning
// Intel RealSense D400 depth cameras" (the theoretical RMS error z^2 * subpixel / (f * baseline)).
constexpr double kRealsenseBaselineM = 0.050;    // D435 stereo baseline; right imager on the left imager's +x side
constexpr double kRealsenseSubpixelPx = 0.08;    // typical RMS subpixel error on a textured (projected) target
constexpr double kRealsenseMinDepthM = 0.2;      // range of the project's D4xx model
constexpr double kRealsenseMaxDepthM = 6.0;
constexpr double kSpeckleFraction = 0.015;       // our choice: holes cover 1.5 % of the image (plus < one blob)
constexpr double kSpeckleMinRadiusPx = 1.0;      // our choice: blobs are discs 1-3 px in radius
constexpr double kSpeckleMaxRadiusPx = 3.0;
constexpr double kFlyingPixelProbability = 0.3;  // our choice: a pixel on a depth edge reads between the two sides
constexpr double kRealsenseColorSigma = 1.5;     // levels of 255; our choice, a little cleaner than the Kinect's

// Shared by both models.
constexpr double kDropoutStartRad = 70 * kDegree;  // grazing dropout ramps from 0 at 70° ([N]: unreliable past ~70°)
constexpr double kDropoutFullRad = 85 * kDegree;   // to 1 at 85°
constexpr float kEdgeJumpM = 0.03f;                // a depth edge: neighbours more than 3 cm apart
// The depth image is stored as a 16-bit PNG in millimetres; its rounding adds step^2/12 of variance, which is
// subtracted from the Gaussian so that the stored image has the published total sigma.
constexpr double kPngStepM = 0.001;

constexpr uint8_t kEdge = 1;      // mask bit: next to a depth edge
constexpr uint8_t kOccluded = 2;  // mask bit: not seen by the projector / right imager
constexpr uint8_t kSpeckle = 4;   // mask bit: inside a speckle hole
constexpr int kAngleBins = 256;  // angle terms are tabulated over cos(theta) in [0, 1]: 0.2° steps at 85°

/// Standard normal quantiles at (i + 0.5) / 65536, so 16 random bits give one normal sample (tails cut at 4.2).
std::vector<float> BuildNormalTable() {
  constexpr int kSize = 1 << 16;
  std::vector<float> table(kSize);
  double x = 0;
  for (int i = kSize / 2; i < kSize; ++i) {  // walk outwards; Newton on the upper tail Q(x) = q from the last root
    const double q = (kSize - i - 0.5) / kSize;
    for (int iteration = 0; iteration < 20; ++iteration) {
      const double tail = 0.5 * std::erfc(x / std::numbers::sqrt2);
      const double density = std::exp(-0.5 * x * x) / std::sqrt(2 * std::numbers::pi);
      const double step = (tail - q) / density;
      x += step;
      if (std::abs(step) < 1e-12) break;
    }
    table[i] = static_cast<float>(x);
    table[kSize - 1 - i] = static_cast<float>(-x);
  }
  return table;
}

const float* NormalTable() {
  static const std::vector<float> table = BuildNormalTable();
  return table.data();
}

/// Standard normal quantiles at (i + 0.5) / 256, from 8 random bits: a 1 KB table that stays in L1, for the lateral
/// jitter, which is rounded to whole pixels anyway (tails cut at 2.7).
const float* CoarseNormalTable() {
  static const std::vector<float> table = [] {
    std::vector<float> coarse(256);
    for (int i = 0; i < 256; ++i) coarse[i] = NormalTable()[256 * i + 128];
    return coarse;
  }();
  return table.data();
}

/// The standard normal sample in 16-bit slot `slot` (0..3) of `bits`.
inline float Gauss(const float* table, uint64_t bits, int slot) { return table[(bits >> (16 * slot)) & 0xFFFF]; }
/// The coarse standard normal sample in 8-bit slot `slot` (0..7) of `bits`.
inline float CoarseGauss(const float* table, uint64_t bits, int slot) { return table[(bits >> (8 * slot)) & 0xFF]; }
/// The uniform [0, 1) sample in 16-bit slot `slot` (0..3) of `bits`.
inline float Uniform16(uint64_t bits, int slot) {
  return static_cast<float>((bits >> (16 * slot)) & 0xFFFF) * (1.0f / 65536.0f);
}
/// The uniform [0, 1) sample, in 1/256 steps, in 8-bit slot `slot` (0..7) of `bits`.
inline float Uniform8(uint64_t bits, int slot) {
  return static_cast<float>((bits >> (8 * slot)) & 0xFF) * (1.0f / 256.0f);
}

/// What the angle theta between the viewing ray and the surface normal does to a reading.
struct AngleTerms {
  float lateral_sigma_px = 0;  ///< Kinect lateral sigma [N]
  float axial_extra_m = 0;     ///< Kinect extra axial sigma times sqrt(z) [N]
  float dropout = 0;           ///< probability of no reading
};

std::vector<AngleTerms> BuildAngleTerms() {
  std::vector<AngleTerms> terms(kAngleBins);
  for (int bin = 0; bin < kAngleBins; ++bin) {
    const double theta = std::min(std::acos(static_cast<double>(bin) / (kAngleBins - 1)), 89 * kDegree);
    const double ratio = theta / (std::numbers::pi / 2 - theta);
    terms[bin].lateral_sigma_px =
        static_cast<float>(std::min(kKinectLateralSigmaPx + kKinectLateralAnglePx * ratio, kKinectMaxLateralSigmaPx));
    terms[bin].axial_extra_m =
        theta > kKinectAngleTermStartRad ? static_cast<float>(kKinectAngleSigmaM * ratio * ratio) : 0.0f;
    terms[bin].dropout =
        static_cast<float>(std::clamp((theta - kDropoutStartRad) / (kDropoutFullRad - kDropoutStartRad), 0.0, 1.0));
  }
  return terms;
}

const AngleTerms* AngleTable() {
  static const std::vector<AngleTerms> terms = BuildAngleTerms();
  return terms.data();
}

/// The AngleTable bin of each pixel (CV_8UC1): cos(theta) between the reversed viewing ray and the normal, in
/// kAngleBins steps over [0, 1]; bin 0 (90°) where there is no surface or it faces away. Rays come from the pinhole
/// part of the intrinsics: distortion moves them by a few degrees at most, at the corners.
cv::Mat AngleBins(const cv::Mat& normals_camera, const CameraIntrinsics& camera) {
  cv::Mat bins(normals_camera.size(), CV_8UC1);
  std::vector<float> ray_x(normals_camera.cols);
  for (int u = 0; u < normals_camera.cols; ++u) ray_x[u] = static_cast<float>((u - camera.cx_px) / camera.fx_px);
  for (int v = 0; v < normals_camera.rows; ++v) {
    const float ray_y = static_cast<float>((v - camera.cy_px) / camera.fy_px);
    const float* normal = normals_camera.ptr<float>(v);
    uint8_t* out = bins.ptr<uint8_t>(v);
    for (int u = 0; u < normals_camera.cols; ++u, normal += 3) {
      const float dot = -(normal[0] * ray_x[u] + normal[1] * ray_y + normal[2]);
      const float cos_theta = dot / std::sqrt(ray_x[u] * ray_x[u] + ray_y * ray_y + 1.0f);
      out[u] = static_cast<uint8_t>(std::clamp(cos_theta, 0.0f, 1.0f) * (kAngleBins - 1) + 0.5f);
    }
  }
  return bins;
}

/// True when two neighbouring depths straddle an edge: both surfaces and far apart.
inline bool IsJump(float a, float b) { return a > 0 && b > 0 && std::abs(a - b) > kEdgeJumpM; }

/// kEdge on pixels with a surface whose 4-neighbour is across a depth jump or has no surface.
cv::Mat EdgeMask(const cv::Mat& depth_m) {
  cv::Mat mask = cv::Mat::zeros(depth_m.size(), CV_8UC1);
  const auto mark = [](float a, float b, uint8_t& mark_a, uint8_t& mark_b) {
    if (!IsJump(a, b) && (a > 0) == (b > 0)) return;  // the common case: no store
    if (a > 0) mark_a = kEdge;
    if (b > 0) mark_b = kEdge;
  };
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* row = depth_m.ptr<float>(v);
    uint8_t* out = mask.ptr<uint8_t>(v);
    for (int u = 0; u + 1 < depth_m.cols; ++u) mark(row[u], row[u + 1], out[u], out[u + 1]);
    if (v + 1 == depth_m.rows) break;
    const float* below = depth_m.ptr<float>(v + 1);
    uint8_t* out_below = mask.ptr<uint8_t>(v + 1);
    for (int u = 0; u < depth_m.cols; ++u) mark(row[u], below[u], out[u], out_below[u]);
  }
  return mask;
}

/// Sets kOccluded where a second view `baseline_m` along +x (projector or right imager) cannot see the surface:
/// scanning right to left, a point is hidden when a point to its right lands at or left of it in the second view
/// (column u - f b / z). With `outside_view`, also where it falls off the second view's left border (D4xx band).
void MarkOccluded(const cv::Mat& depth_m, double focal_baseline_px_m, bool outside_view, cv::Mat& mask) {
  const float focal_baseline = static_cast<float>(focal_baseline_px_m);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* row = depth_m.ptr<float>(v);
    uint8_t* out = mask.ptr<uint8_t>(v);
    float nearest_column = std::numeric_limits<float>::infinity();
    for (int u = depth_m.cols - 1; u >= 0; --u) {
      if (row[u] <= 0) continue;
      const float column = static_cast<float>(u) - focal_baseline / row[u];
      if (column >= nearest_column || (outside_view && column < 0)) out[u] |= kOccluded;
      nearest_column = std::min(nearest_column, column);
    }
  }
}

/// Sets kSpeckle on random discs until they cover kSpeckleFraction of the image.
void MarkSpeckles(cv::Mat& mask, Rng& rng) {
  const int64_t target_px = static_cast<int64_t>(kSpeckleFraction * mask.rows * mask.cols);
  for (int64_t covered_px = 0; covered_px < target_px;) {
    const int centre_u = rng.Int(0, mask.cols - 1);
    const int centre_v = rng.Int(0, mask.rows - 1);
    const double radius_px = rng.Uniform(kSpeckleMinRadiusPx, kSpeckleMaxRadiusPx);
    const int reach = static_cast<int>(radius_px);
    for (int v = std::max(0, centre_v - reach); v <= std::min(mask.rows - 1, centre_v + reach); ++v) {
      uint8_t* out = mask.ptr<uint8_t>(v);
      for (int u = std::max(0, centre_u - reach); u <= std::min(mask.cols - 1, centre_u + reach); ++u) {
        const int du = u - centre_u, dv = v - centre_v;
        if (du * du + dv * dv > radius_px * radius_px || (out[u] & kSpeckle)) continue;
        out[u] |= kSpeckle;
        ++covered_px;
      }
    }
  }
}

/// Rounds |x| < 64 to the nearest integer without a libm call.
inline int RoundSmall(float x) { return static_cast<int>(x + 64.5f) - 64; }

/// The depth reported for a measured disparity of `steps` disparity steps: rounded to a whole step on a grid offset
/// by `phase` steps, then z = (f b / step) / steps. Single precision: steps < 2^13, far inside float's 24 bits.
inline float DepthOfSteps(float steps, float steps_m, float phase) {
  const float quantised = static_cast<float>(static_cast<int>(steps - phase + 0.5f)) + phase;  // steps > 0
  return quantised > 0 ? steps_m / quantised : 0.0f;
}

/// A frame's rendered depth and the maps derived from it: continuous images of one size, so that one index
/// addresses a pixel in all three.
struct SensorMaps {
  const float* depth_m = nullptr;
  const uint8_t* angle_bins = nullptr;
  const uint8_t* mask = nullptr;
  int cols = 0, rows = 0;
};

/// Everything a Kinect pixel needs, computed once per frame.
struct KinectFrame {
  SensorMaps maps;
  float steps_m = 0;         ///< f b / step with f at the 640-wide reference: disparity steps at 1 m
  float quantum_per_m2 = 0;  ///< depth step per z^2: step / (f b)
  const float* normal_table = NormalTable();
  const float* coarse_normal_table = CoarseNormalTable();
  const AngleTerms* angle_terms = AngleTable();
};

/// Draws one 64-bit word per pixel of row v (bytes 0-1 lateral jitter, 2-3 axial noise, 6 dropout, 7 the disparity
/// grid's phase) and finds where each pixel reads from: a pixel jittered by Nguyen's lateral sigma, nearest
/// neighbour, so that no depth is invented across edges. Pixels without a surface jitter by the base sigma, so
/// silhouettes fray both ways. A separate pass, so that the lookups below do not wait on this chain.
void KinectRowSources(const KinectFrame& frame, int v, Rng& rng, uint64_t* bits, int* sources) {
  const SensorMaps& maps = frame.maps;
  const uint8_t* own_bins = maps.angle_bins + static_cast<size_t>(v) * maps.cols;
  for (int u = 0; u < maps.cols; ++u) {
    bits[u] = rng.Next();
    const float sigma_px = own_bins[u] > 0 ? frame.angle_terms[own_bins[u]].lateral_sigma_px : kKinectLateralSigmaPx;
    const int su = u + RoundSmall(sigma_px * CoarseGauss(frame.coarse_normal_table, bits[u], 0));
    const int sv = v + RoundSmall(sigma_px * CoarseGauss(frame.coarse_normal_table, bits[u], 1));
    sources[u] = std::clamp(sv, 0, maps.rows - 1) * maps.cols + std::clamp(su, 0, maps.cols - 1);
  }
}

/// One Kinect reading: the reading at pixel `source` after range, shadow, edge and grazing dropouts, axial noise
/// and disparity steps.
float KinectReading(const KinectFrame& frame, int source, uint64_t bits) {
  const float z = frame.maps.depth_m[source];
  const uint8_t mask = frame.maps.mask[source];
  if (z < kKinectMinDepthM || z > kKinectMaxDepthM || (mask & kOccluded)) return 0;
  const AngleTerms& terms = frame.angle_terms[frame.maps.angle_bins[source]];
  const float keep = (1 - terms.dropout) * ((mask & kEdge) ? 1 - static_cast<float>(kKinectEdgeDropout) : 1.0f);
  if (Uniform8(bits, 6) >= keep) return 0;
  // [N]'s sigma is the measured total: disparity steps (q^2 / 12) and the PNG's 1 mm steps add their share.
  float sigma_m = static_cast<float>(KinectAxialSigma(z));
  if (terms.axial_extra_m > 0) sigma_m += terms.axial_extra_m / std::sqrt(z);
  const float quantum_m = frame.quantum_per_m2 * z * z;
  constexpr float kPngVariance = static_cast<float>(kPngStepM * kPngStepM / 12);
  const float variance = sigma_m * sigma_m - quantum_m * quantum_m / 12 - kPngVariance;
  // The sensor measures disparity d = f b / z: the noise is drawn there, sigma_d = sigma_z f b / z^2 [KE].
  const float inverse_z = 1 / z;
  const float steps = frame.steps_m * inverse_z;
  const float sigma_steps = std::sqrt(std::max(0.0f, variance)) * steps * inverse_z;
  return DepthOfSteps(steps + sigma_steps * Gauss(frame.normal_table, bits, 1), frame.steps_m, Uniform8(bits, 7));
}

cv::Mat KinectDepth(const cv::Mat& depth_m, const cv::Mat& normals_camera, const CameraIntrinsics& camera, Rng& rng) {
  const cv::Mat depth = depth_m.isContinuous() ? depth_m : depth_m.clone();
  const cv::Mat angle_bins = AngleBins(normals_camera, camera);
  cv::Mat mask = EdgeMask(depth);
  const int band_px = 2 * kKinectEdgeBandPx - 1;  // 1 px marked on each side, dilated to kKinectEdgeBandPx
  cv::dilate(mask, mask, cv::Mat::ones(band_px, band_px, CV_8UC1));
  MarkOccluded(depth, camera.fx_px * kKinectBaselineM, false, mask);  // shadows in this image's pixels
  KinectFrame frame{{depth.ptr<float>(), angle_bins.ptr<uint8_t>(), mask.ptr<uint8_t>(), depth.cols, depth.rows}};
  // Disparity is quantised on the sensor's own 640-wide image: f there is fx scaled to that width.
  const double focal_baseline_px_m = camera.fx_px * kKinectReferenceWidthPx / camera.width * kKinectBaselineM;
  frame.steps_m = static_cast<float>(focal_baseline_px_m / kKinectDisparityStepPx);
  frame.quantum_per_m2 = static_cast<float>(kKinectDisparityStepPx / focal_baseline_px_m);
  cv::Mat noisy(depth.size(), CV_32FC1);
  std::vector<uint64_t> bits(depth.cols);
  std::vector<int> sources(depth.cols);
  for (int v = 0; v < depth.rows; ++v) {
    KinectRowSources(frame, v, rng, bits.data(), sources.data());
    float* out = noisy.ptr<float>(v);
    for (int u = 0; u < depth.cols; ++u) out[u] = KinectReading(frame, sources[u], bits[u]);
  }
  return noisy;
}

/// The depth across the largest jump among the 4-neighbours of pixel `index`, or 0 when none.
float AcrossEdge(const SensorMaps& maps, int index) {
  const int u = index % maps.cols, v = index / maps.cols;
  const float z = maps.depth_m[index];
  float across = 0;
  const int neighbours[4][2] = {{0, -1}, {0, 1}, {-1, 0}, {1, 0}};
  for (const auto& step : neighbours) {
    const int nv = v + step[0], nu = u + step[1];
    if (nv < 0 || nu < 0 || nv >= maps.rows || nu >= maps.cols) continue;
    const float other = maps.depth_m[nv * maps.cols + nu];
    if (IsJump(z, other) && std::abs(other - z) > std::abs(across - z)) across = other;
  }
  return across;
}

/// Everything a D4xx pixel needs, computed once per frame.
struct RealsenseFrame {
  SensorMaps maps;
  double fx_px = 0;
  const float* normal_table = NormalTable();
  const AngleTerms* angle_terms = AngleTable();
};

/// One D4xx reading at pixel `index`: range, occlusion, speckle and grazing dropouts, flying pixels, axial noise.
float RealsenseReading(const RealsenseFrame& frame, int index, Rng& rng) {
  const SensorMaps& maps = frame.maps;
  float z = maps.depth_m[index];
  const uint8_t mask = maps.mask[index];
  if (z < kRealsenseMinDepthM || z > kRealsenseMaxDepthM || (mask & (kOccluded | kSpeckle))) return 0;
  const uint64_t bits = rng.Next();  // drawn only for pixels that may give a reading
  if (Uniform16(bits, 1) < frame.angle_terms[maps.angle_bins[index]].dropout) return 0;
  if ((mask & kEdge) && Uniform16(bits, 2) < kFlyingPixelProbability) {
    const float across = AcrossEdge(maps, index);
    if (across > 0) z += Uniform16(bits, 3) * (across - z);
  }
  const double sigma_m = RealsenseAxialSigma(z, frame.fx_px);
  const double sigma_g = std::sqrt(std::max(0.0, sigma_m * sigma_m - kPngStepM * kPngStepM / 12));
  return static_cast<float>(z + sigma_g * Gauss(frame.normal_table, bits, 0));
}

cv::Mat RealsenseDepth(const cv::Mat& depth_m, const cv::Mat& normals_camera, const CameraIntrinsics& camera,
                       Rng& rng) {
  const cv::Mat depth = depth_m.isContinuous() ? depth_m : depth_m.clone();
  const cv::Mat angle_bins = AngleBins(normals_camera, camera);
  cv::Mat mask = EdgeMask(depth);
  MarkOccluded(depth, camera.fx_px * kRealsenseBaselineM, true, mask);
  MarkSpeckles(mask, rng);
  const SensorMaps maps{depth.ptr<float>(), angle_bins.ptr<uint8_t>(), mask.ptr<uint8_t>(), depth.cols, depth.rows};
  const RealsenseFrame frame{maps, camera.fx_px};
  cv::Mat noisy(depth.size(), CV_32FC1);
  float* out = noisy.ptr<float>();
  for (int index = 0; index < depth.rows * depth.cols; ++index) out[index] = RealsenseReading(frame, index, rng);
  return noisy;
}

}  // namespace

NoiseModel ParseNoiseModel(const std::string& name) {
  if (name == "none") return NoiseModel::kNone;
  if (name == "kinect") return NoiseModel::kKinect;
  if (name == "realsense") return NoiseModel::kRealsense;
  throw std::invalid_argument("unknown noise model '" + name + "' (choices: none, kinect, realsense)");
}

std::string NoiseModelName(NoiseModel model) {
  switch (model) {
    case NoiseModel::kNone: return "none";
    case NoiseModel::kKinect: return "kinect";
    case NoiseModel::kRealsense: return "realsense";
  }
  throw std::invalid_argument("unknown noise model " + std::to_string(static_cast<int>(model)));
}

double KinectAxialSigma(double depth_m) {
  return kKinectSigmaAt04M + kKinectSigmaQuadratic * (depth_m - 0.4) * (depth_m - 0.4);
}

double RealsenseAxialSigma(double depth_m, double fx_px) {
  return depth_m * depth_m * kRealsenseSubpixelPx / (fx_px * kRealsenseBaselineM);
}

cv::Mat ApplyDepthNoise(NoiseModel model, const cv::Mat& depth_m, const cv::Mat& normals_camera,
                        const CameraIntrinsics& camera, Rng& rng) {
  KS_THROW_UNLESS(depth_m.type() == CV_32FC1, depth_m.type(), CV_32FC1);
  KS_THROW_UNLESS(normals_camera.type() == CV_32FC3, normals_camera.type(), CV_32FC3);
  KS_THROW_UNLESS(depth_m.cols == camera.width && depth_m.rows == camera.height, depth_m.cols, depth_m.rows,
                  camera.width, camera.height);
  KS_THROW_UNLESS(normals_camera.size() == depth_m.size(), normals_camera.cols, normals_camera.rows, depth_m.cols,
                  depth_m.rows);
  camera.Validate();
  switch (model) {
    case NoiseModel::kNone: return depth_m.clone();
    case NoiseModel::kKinect: return KinectDepth(depth_m, normals_camera, camera, rng);
    case NoiseModel::kRealsense: return RealsenseDepth(depth_m, normals_camera, camera, rng);
  }
  throw std::invalid_argument("unknown noise model " + std::to_string(static_cast<int>(model)));
}

cv::Mat ApplyColorNoise(NoiseModel model, const cv::Mat& color_bgr, Rng& rng) {
  KS_THROW_UNLESS(color_bgr.type() == CV_8UC3, color_bgr.type(), CV_8UC3);
  if (model == NoiseModel::kNone) return color_bgr.clone();
  const float sigma = static_cast<float>(model == NoiseModel::kKinect ? kKinectColorSigma : kRealsenseColorSigma);
  std::vector<int8_t> offsets(1 << 16);  // round(sigma N) for 16 random bits: what the noise adds to a level
  for (size_t i = 0; i < offsets.size(); ++i) offsets[i] = static_cast<int8_t>(RoundSmall(sigma * NormalTable()[i]));
  cv::Mat noisy(color_bgr.size(), CV_8UC3);
  const int values_per_row = color_bgr.cols * 3;
  for (int v = 0; v < color_bgr.rows; ++v) {
    const uint8_t* in = color_bgr.ptr<uint8_t>(v);
    uint8_t* out = noisy.ptr<uint8_t>(v);
    uint64_t bits = 0;
    for (int i = 0; i < values_per_row; ++i) {
      if (i % 4 == 0) bits = rng.Next();  // four 16-bit samples per draw
      const int level = in[i] + offsets[(bits >> (16 * (i % 4))) & 0xFFFF];
      out[i] = static_cast<uint8_t>(std::clamp(level, 0, 255));
    }
  }
  return noisy;
}

}  // namespace keyshape::sim
