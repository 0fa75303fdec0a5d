#pragma once
/// What keyshape knows of an object category by its name alone: the grid edge that holds its instances, and how its
/// keypoints mirror. Both travel in dataset.json and a model's metadata, so no stage needs to be told them twice.
///
/// Built-in grids: mug 0.24 m, shoe 0.40 m. Mirroring is the grid's x flip (training's augmentation): a keypoint named
/// `left_X` (or `X_left`) and one named `right_X` (`X_right`) swap, every other keypoint is its own image.

#include <optional>
#include <string>
#include <vector>

namespace keyshape {

/// The grid edge (metres) of a built-in category, or nothing for another.
std::optional<double> BuiltinGridExtent(const std::string& category);

/// For each of `names`, the index of the keypoint the mirror takes it to (an involution: mirror[mirror[i]] == i).
std::vector<int> KeypointMirror(const std::vector<std::string>& names);

/// Empty when `mirror` is a valid mirror of `count` keypoints (indices in range, each pair swapping both ways), else
/// what is wrong with it.
std::string KeypointMirrorProblem(const std::vector<int>& mirror, size_t count);

}  // namespace keyshape
