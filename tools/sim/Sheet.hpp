#pragma once
/// Contact sheets of generated instances: what a category's random draws look like, with their keypoints.

#include <functional>
#include <string>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "tools/sim/ObjectModel.hpp"

namespace keyshape::sim {

/// The colour of keypoint k in every picture keyshape draws (BGR).
cv::Scalar KeypointColor(size_t k);

/// Keypoint k as a dot at `at` with a white rim, a ring where `visible` is false.
void DrawKeypoint(cv::Mat& image_bgr, cv::Point at, size_t k, bool visible, int radius_px);

/// Renders `model` alone from a three-quarter view, framed to fit, with its keypoints drawn as coloured dots
/// (hidden ones as rings); BGR, `size_px` square.
cv::Mat RenderInstanceTile(const ObjectModel& model, int size_px);

/// A grid of `columns` x `rows` tiles of instances `make(0)`, `make(1)`, ... with a title and a keypoint legend.
cv::Mat RenderInstanceSheet(const std::string& title, const std::function<ObjectModel(int)>& make, int columns,
                            int rows, int tile_px = 256);

}  // namespace keyshape::sim
