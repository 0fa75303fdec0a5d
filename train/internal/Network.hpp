#pragma once
/// The shape completer with keypoint heads as a TorchScript module built in C++ (LibTorch: train/ and infer/ only).
///
/// A 3D U-Net over the partial grid: per level two 3x3x3 convolutions with group normalisation and ReLU, max pooling
/// down, a 2x2x2 stride-2 transposed convolution up (or nearest-neighbour upsampling + a 3x3x3 convolution: slower
/// here, see bench_train), skip connections by concatenation. Heads on the full-resolution features: occupancy logits, and per
/// keypoint a heatmap whose softmax over the grid weights the voxel centres (integral regression: a position in the
/// grid frame, metres); a validity logit per keypoint from the pooled bottleneck features.
///
/// Training supervises the heatmaps too (TrainConfig::heatmap_weight), through heat(features) -> logits [B, K, R^3].
///
/// forward(partial: uint8 [B, R, R, R] of 0 unknown / 1 free / 2 occupied)
///   -> (occupancy logits float [B, R, R, R], keypoints float [B, K, 3], keypoint validity logits float [B, K])
///
/// The shape head is either a 1x1x1 convolution on the full-resolution features (the grid decoder), or the point
/// decoder of IF-Nets and Convolutional Occupancy Networks: every level's features (and the input) read by trilinear
/// grid_sample at continuous points, with the points' positions, through a small MLP. A point decoder's module also
/// has query(partial, points float [B, P, 3], metres in the grid frame) -> logits [B, P], and the pieces it is made of,
/// features(partial) -> List[Tensor] and field(features, points), so that a fine grid is read in chunks from one
/// pass of the convolutions; forward's grid is the field at the voxel centres.
///
/// The module trains with C++ autograd (its parameters require gradients) and `save()`s an archive that Python's
/// `torch.jit.load` runs as it is.

#include <cstdint>
#include <string>

#include <torch/script.h>

namespace keyshape::train {

struct NetworkConfig {
  int resolution = 32;     ///< R: the grid's voxels a side (divisible by 2^(levels-1))
  double extent_m = 0.24;  ///< the grid's edge: keypoints come out in metres
  int keypoints = 3;
  int width = 8;           ///< channels at full resolution; doubled per level down
  int levels = 4;          ///< resolutions R, R/2, ..., R/2^(levels-1)
  uint64_t seed = 0;       ///< initial weights
  /// Up a level: true, a 2x2x2 stride-2 transposed convolution; false, nearest-neighbour upsampling + a 3x3x3
  /// convolution. On 2 cores with libtorch 1.13 (bench_train) the transposed one trains at 22.9 samples/s against
  /// 13.0 and infers in 24.9 ms against 28.0 at batch 1.
  bool transposed = true;
  bool points = false;     ///< the shape head: the point decoder, or (false) the grid decoder
  int hidden = 32;         ///< the point decoder's MLP width
  /// Categories the network is told apart by (issue 24's one network for several): above 1, C one-hot input planes
  /// from the buffer `category_code` [1, C, 1, 1, 1] (SetCategory) join the partial grid's two.
  int categories = 1;

  void Validate() const;
};

/// A freshly initialised network (PyTorch's default initialisation), in training mode.
torch::jit::Module MakeNetwork(const NetworkConfig& config);

/// The TorchScript source of the network's methods (what `MakeNetwork` defines).
std::string NetworkSource(const NetworkConfig& config);

/// What a network of several categories (NetworkConfig::categories) reads and answers for every sample of what
/// follows: the category's input planes; its grid's edge, where the keypoints' voxel centres and a point decoder's
/// coordinates lie; and which of the union of the categories' keypoints the heads give (all of them in training, a
/// category's own in a model exported for it).
struct CategoryView {
  int category = 0;
  double extent_m = 0.24;
  int first_keypoint = 0;
  int keypoints = 0;  ///< 0: all of them
};
void SetCategory(torch::jit::Module& module, const CategoryView& view);

/// The trainable tensors of `module`, in registration order.
std::vector<torch::Tensor> Parameters(const torch::jit::Module& module);

int64_t ParameterCount(const torch::jit::Module& module);

struct NetworkOutput {
  torch::Tensor occupancy_logits;  ///< [B, R, R, R]
  torch::Tensor keypoints;         ///< [B, K, 3], grid frame, metres
  torch::Tensor valid_logits;      ///< [B, K]
  torch::Tensor heat_logits;       ///< [B, K, R^3]: the keypoint heatmaps before their softmax
};

/// The network's outputs for `partial`: the shape at the voxel centres, or with `points` [B, P, 3] (a point decoder
/// only) the field there (occupancy_logits [B, P]).
NetworkOutput RunNetwork(torch::jit::Module& module, const torch::Tensor& partial, const torch::Tensor& points = {});

/// The keypoint heatmaps' loss: summed over the valid keypoints (`valid` [B, K] of 0 or 1), the KL divergence from a
/// Gaussian of `sigma_m` around the labelled keypoint (`keypoints` [B, K, 3]), taken over the voxel centres
/// (`centres` [R^3, 3]), to the softmax of the heatmap (`heat_logits` [B, K, R^3]). Integral regression alone lets a
/// heatmap spread over every place a keypoint might be, and its mean lands between them (a mug's handle near the
/// body's centre); this term makes it commit.
torch::Tensor HeatmapDivergence(const torch::Tensor& heat_logits, const torch::Tensor& keypoints,
                                const torch::Tensor& valid, const torch::Tensor& centres, double sigma_m);

}  // namespace keyshape::train
