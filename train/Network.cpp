#include "train/internal/Network.hpp"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <cstdio>
#include <sstream>

#include "datasets/Error.hpp"

namespace keyshape::train {
namespace {

int Channels(const NetworkConfig& c, int level) { return c.width << level; }
int Groups(int channels) { return std::max(1, channels / 4); }
/// The partial grid's two planes (free, occupied), and the category's one-hot planes of a network of several.
int InputChannels(const NetworkConfig& c) { return 2 + (c.categories > 1 ? c.categories : 0); }

/// Voxel centres in the grid frame, [R^3, 3] in the arrays' C order ([i, j, k] along x, y, z).
torch::Tensor VoxelCentres(int R, double extent_m) {
  const torch::Tensor axis = (torch::arange(R, torch::kFloat32) + 0.5f) * static_cast<float>(extent_m / R);
  const auto mesh = torch::meshgrid({axis, axis, axis}, "ij");
  return torch::stack({mesh[0].flatten(), mesh[1].flatten(), mesh[2].flatten()}, 1);
}

/// The arguments `unit` takes for the convolution named `name`.
std::string UnitArgs(const std::string& name, int channels) {
  return "self." + name + "_w, self." + name + "_b, self." + name + "_gw, self." + name + "_gb, " +
         std::to_string(Groups(channels));
}

}  // namespace

void NetworkConfig::Validate() const {
  KS_THROW_UNLESS(levels >= 1 && levels <= 5, levels);
  KS_THROW_UNLESS(resolution >= 4 && resolution % (1 << (levels - 1)) == 0,
                  "the resolution must be divisible by 2^(levels-1)", resolution, levels);
  KS_THROW_UNLESS(width >= 4 && width % 4 == 0 && width <= 256, "the width must be a multiple of 4 up to 256", width);
  KS_THROW_UNLESS(keypoints >= 0 && keypoints <= 64, keypoints);
  KS_THROW_UNLESS(std::isfinite(extent_m) && extent_m > 0, extent_m);
  KS_THROW_UNLESS(hidden >= 4 && hidden <= 1024, hidden);
  KS_THROW_UNLESS(categories >= 1 && categories <= 16, categories);
}

std::string NetworkSource(const NetworkConfig& c) {
  std::ostringstream s;
  s << "def unit(self, x: Tensor, w: Tensor, b: Tensor, gw: Tensor, gb: Tensor, groups: int) -> Tensor:\n"
       "    x = torch.conv3d(x, w, b, [1, 1, 1], [1, 1, 1])\n"
       "    return torch.relu(torch.group_norm(x, groups, gw, gb, 1e-05, False))\n\n";
  // The trunk: the input's two channels, the encoder, and the decoder up to full resolution. The point decoder
  // keeps every level's features ([input, full resolution, ..., bottleneck]); the grid decoder needs the last.
  s << "def features(self, partial: Tensor) -> List[Tensor]:\n"
       "    if partial.size(0) == 1:\n"
       "        # libtorch 1.13 convolves a batch of one on a slow path: 130 ms against 8 ms a sample at 32^3, 2 cores\n"
       "        partial = torch.cat([partial, partial], 0)\n"
       "    x = torch.stack([torch.eq(partial, 1), torch.eq(partial, 2)], 1).float()\n";
  if (c.categories > 1) {
    s << "    x = torch.cat([x, self.category_code.expand(x.size(0), -1, " << c.resolution << ", " << c.resolution
      << ", " << c.resolution << ")], 1)\n";
  }
  for (int l = 0; l < c.levels; ++l) {
    const std::string in = l == 0 ? "x" : "torch.max_pool3d(e" + std::to_string(l - 1) + ", [2, 2, 2], [2, 2, 2])";
    const std::string n = "enc" + std::to_string(l);
    s << "    e" << l << " = self.unit(self.unit(" << in << ", " << UnitArgs(n + "a", Channels(c, l)) << "), "
      << UnitArgs(n + "b", Channels(c, l)) << ")\n";
  }
  s << "    d = e" << c.levels - 1 << "\n";
  s << "    levels: List[Tensor] = [d]\n";
  for (int l = c.levels - 2; l >= 0; --l) {
    const int side = c.resolution >> l;
    const std::string n = "dec" + std::to_string(l);
    const std::string up = "up" + std::to_string(l);
    if (c.transposed) {
      s << "    u = torch.relu(torch.group_norm(torch.conv_transpose3d(d, self." << up << "_w, self." << up
        << "_b, [2, 2, 2]), " << Groups(Channels(c, l)) << ", self." << up << "_gw, self." << up << "_gb, 1e-05, False))\n";
    } else {
      s << "    u = self.unit(torch.upsample_nearest3d(d, [" << side << ", " << side << ", " << side << "]), "
        << UnitArgs(up, Channels(c, l)) << ")\n";
    }
    s << "    d = self.unit(self.unit(torch.cat([u, e" << l << "], 1), " << UnitArgs(n + "a", Channels(c, l)) << "), "
      << UnitArgs(n + "b", Channels(c, l)) << ")\n";
    s << "    levels.insert(0, d)\n";
  }
  s << "    levels.insert(0, x)\n"
       "    return levels\n\n";
  // The keypoint heads: a heatmap per keypoint on the full-resolution features, its softmax weighting the voxel
  // centres; validity from the pooled bottleneck.
  // A network of several categories answers with its category's share of the union of their keypoints (SetCategory).
  const std::string share = c.categories > 1 ? ".narrow(1, self.kp_first, self.kp_count)" : "";
  s << "def heat(self, features: List[Tensor]) -> Tensor:\n"
       "    return torch.conv3d(features[1], self.kp_w, self.kp_b).flatten(2)" << share << "\n\n";
  s << "def heads(self, features: List[Tensor]) -> Tuple[Tensor, Tensor]:\n"
       "    keypoints = torch.matmul(torch.softmax(self.heat(features), 2), self.centres)\n"
       "    pooled = torch.mean(features[-1], [2, 3, 4])\n"
       "    valid = (torch.matmul(pooled, self.valid_w.t()) + self.valid_b)" << share << "\n"
       "    return (keypoints, valid)\n\n";
  if (c.points) {
    // The grid's edge: a number in the source, or for a network of several categories its attribute (SetCategory).
    char literal[32];
    std::snprintf(literal, sizeof literal, "%.17g", c.extent_m);
    const std::string extent = c.categories > 1 ? "self.extent" : literal;
    s << "def mlp(self, h: Tensor) -> Tensor:\n"
         "    h = torch.relu(torch.matmul(self.mlp0_w, h) + self.mlp0_b.unsqueeze(1))\n"
         "    h = torch.relu(torch.matmul(self.mlp1_w, h) + self.mlp1_b.unsqueeze(1))\n"
         "    return (torch.matmul(self.mlp2_w, h) + self.mlp2_b.unsqueeze(1)).squeeze(1)\n\n";
    // points [B, P, 3], metres in the grid frame -> [B, P]: every level's features read trilinearly at the points
    // (grid_sample: its coordinates run z, y, x over [D, H, W] = [i, j, k]; -1 and 1 are the grid's faces), with the
    // points' positions, through the MLP. Features of a batch of one come doubled (see features).
    s << "def field(self, features: List[Tensor], points: Tensor) -> Tensor:\n"
         "    n = points.size(0)\n"
         "    if features[0].size(0) > n:\n"
         "        points = points.expand(features[0].size(0), -1, -1)\n"
         "    b = points.size(0)\n"
         "    p = points.size(1)\n"
         "    g = points * (2.0 / " << extent << ") - 1.0\n"
         "    at = g.flip([2]).reshape(b, 1, 1, p, 3)\n"
         "    parts: List[Tensor] = []\n"
         "    for f in features:\n"
         "        parts.append(torch.grid_sampler(f, at, 0, 1, False).reshape(b, f.size(1), p))\n"
         "    parts.append(g.transpose(1, 2))\n"
         "    return self.mlp(torch.cat(parts, 1))[:n]\n\n";
    // The field at the voxel centres, as field() reads it there: trilinear upsampling samples where grid_sample does.
    s << "def dense(self, features: List[Tensor]) -> Tensor:\n"
         "    b = features[0].size(0)\n"
         "    parts: List[Tensor] = []\n"
         "    for f in features:\n"
         "        if f.size(2) != " << c.resolution << ":\n"
         "            f = torch.upsample_trilinear3d(f, [" << c.resolution << ", " << c.resolution << ", "
      << c.resolution << "], False, None, None, None)\n"
         "        parts.append(f.flatten(2))\n"
         "    parts.append((self.centres * (2.0 / " << extent << ") - 1.0).t().unsqueeze(0).expand(b, -1, -1))\n"
         "    return self.mlp(torch.cat(parts, 1)).reshape(b, " << c.resolution << ", " << c.resolution << ", "
      << c.resolution << ")\n\n";
    s << "def query(self, partial: Tensor, points: Tensor) -> Tensor:\n"
         "    return self.field(self.features(partial), points)\n\n";
  } else {
    s << "def dense(self, features: List[Tensor]) -> Tensor:\n"
         "    return torch.conv3d(features[1], self.occ_w, self.occ_b).squeeze(1)\n\n";
  }
  s << "def forward(self, partial: Tensor) -> Tuple[Tensor, Tensor, Tensor]:\n"
       "    n = partial.size(0)\n"
       "    features = self.features(partial)\n"
       "    keypoints, valid = self.heads(features)\n"
       "    return (self.dense(features)[:n], keypoints[:n], valid[:n])\n";
  return s.str();
}

torch::jit::Module MakeNetwork(const NetworkConfig& c) {
  c.Validate();
  torch::jit::Module module("keyshape_completer");
  at::Generator generator = at::detail::createCPUGenerator(c.seed);
  // PyTorch's default initialisation of Conv3d and Linear: weights and biases uniform in +-1/sqrt(fan in).
  const auto uniform = [&](std::vector<int64_t> shape, int64_t fan_in) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in));
    return torch::empty(shape).uniform_(-bound, bound, generator);
  };
  const auto add = [&](const std::string& name, torch::Tensor value) {
    module.register_parameter(name, value.set_requires_grad(true), false);
  };
  const auto conv = [&](const std::string& name, int in, int out, int kernel, bool normalised) {
    const int64_t fan_in = int64_t(in) * kernel * kernel * kernel;
    add(name + "_w", uniform({out, in, kernel, kernel, kernel}, fan_in));
    add(name + "_b", uniform({out}, fan_in));
    if (normalised) {
      add(name + "_gw", torch::ones({out}));
      add(name + "_gb", torch::zeros({out}));
    }
  };
  for (int l = 0; l < c.levels; ++l) {
    const std::string n = "enc" + std::to_string(l);
    conv(n + "a", l == 0 ? InputChannels(c) : Channels(c, l - 1), Channels(c, l), 3, true);
    conv(n + "b", Channels(c, l), Channels(c, l), 3, true);
  }
  for (int l = c.levels - 2; l >= 0; --l) {
    if (c.transposed) {  // weight [in, out, 2, 2, 2]; PyTorch's fan in of a transposed convolution: out * 8
      const std::string up = "up" + std::to_string(l);
      add(up + "_w", uniform({Channels(c, l + 1), Channels(c, l), 2, 2, 2}, Channels(c, l) * 8));
      add(up + "_b", uniform({Channels(c, l)}, Channels(c, l) * 8));
      add(up + "_gw", torch::ones({Channels(c, l)}));
      add(up + "_gb", torch::zeros({Channels(c, l)}));
    } else {
      conv("up" + std::to_string(l), Channels(c, l + 1), Channels(c, l), 3, true);
    }
    conv("dec" + std::to_string(l) + "a", 2 * Channels(c, l), Channels(c, l), 3, true);
    conv("dec" + std::to_string(l) + "b", Channels(c, l), Channels(c, l), 3, true);
  }
  if (c.points) {
    // The point decoder's MLP on [every level's channels, the input's, the position's 3].
    int in = InputChannels(c) + 3;
    for (int l = 0; l < c.levels; ++l) in += Channels(c, l);
    const auto linear = [&](const std::string& name, int from, int to) {
      add(name + "_w", uniform({to, from}, from));
      add(name + "_b", uniform({to}, from));
    };
    linear("mlp0", in, c.hidden);
    linear("mlp1", c.hidden, c.hidden);
    linear("mlp2", c.hidden, 1);
  } else {
    conv("occ", c.width, 1, 1, false);
  }
  conv("kp", c.width, c.keypoints, 1, false);
  add("valid_w", uniform({c.keypoints, Channels(c, c.levels - 1)}, Channels(c, c.levels - 1)));
  add("valid_b", uniform({c.keypoints}, Channels(c, c.levels - 1)));
  module.register_buffer("centres", VoxelCentres(c.resolution, c.extent_m));
  if (c.categories > 1) {
    torch::Tensor code = torch::zeros({1, c.categories, 1, 1, 1});
    code[0][0] = 1;
    module.register_buffer("category_code", code);
    module.register_attribute("extent", c10::FloatType::get(), c.extent_m);
    module.register_attribute("kp_first", c10::IntType::get(), int64_t{0});
    module.register_attribute("kp_count", c10::IntType::get(), int64_t{c.keypoints});
  }
  module.register_attribute("training", c10::BoolType::get(), true);
  module.define(NetworkSource(c));
  return module;
}

void SetCategory(torch::jit::Module& module, const CategoryView& view) {
  KS_THROW_UNLESS(module.hasattr("category_code"), "the network reads no category");
  torch::Tensor code = module.attr("category_code").toTensor();
  KS_THROW_UNLESS(view.category >= 0 && view.category < code.size(1), view.category, code.size(1));
  KS_THROW_UNLESS(std::isfinite(view.extent_m) && view.extent_m > 0, view.extent_m);
  const int64_t K = module.attr("kp_w").toTensor().size(0);
  const int64_t count = view.keypoints > 0 ? view.keypoints : K;
  KS_THROW_UNLESS(view.first_keypoint >= 0 && view.first_keypoint + count <= K, view.first_keypoint, count, K);
  torch::NoGradGuard no_grad;
  code.zero_();
  code[0][view.category] = 1;
  torch::Tensor centres = module.attr("centres").toTensor();
  const int R = static_cast<int>(std::lround(std::cbrt(static_cast<double>(centres.size(0)))));
  centres.copy_(VoxelCentres(R, view.extent_m));
  module.setattr("extent", view.extent_m);
  module.setattr("kp_first", int64_t{view.first_keypoint});
  module.setattr("kp_count", count);
}

std::vector<torch::Tensor> Parameters(const torch::jit::Module& module) {
  std::vector<torch::Tensor> out;
  for (const auto& p : module.parameters()) out.push_back(p);
  return out;
}

int64_t ParameterCount(const torch::jit::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

torch::Tensor HeatmapDivergence(const torch::Tensor& heat_logits, const torch::Tensor& keypoints,
                                const torch::Tensor& valid, const torch::Tensor& centres, double sigma_m) {
  const torch::Tensor d2 = (keypoints.unsqueeze(2) - centres.to(keypoints.device())).pow(2).sum(-1);  // [B, K, V]
  const torch::Tensor log_target = torch::log_softmax(-d2 / (2 * sigma_m * sigma_m), 2);
  const torch::Tensor kl = (log_target.exp() * (log_target - torch::log_softmax(heat_logits, 2))).sum(2);
  return (kl * valid).sum();
}

NetworkOutput RunNetwork(torch::jit::Module& module, const torch::Tensor& partial, const torch::Tensor& points) {
  const int64_t n = partial.size(0);
  const c10::IValue features = module.run_method("features", partial);
  const auto heads = module.run_method("heads", features).toTuple();
  const torch::Tensor shape = points.defined() ? module.run_method("field", features, points).toTensor()
                                               : module.run_method("dense", features).toTensor().narrow(0, 0, n);
  return {shape, heads->elements()[0].toTensor().narrow(0, 0, n), heads->elements()[1].toTensor().narrow(0, 0, n),
          module.run_method("heat", features).toTensor().narrow(0, 0, n)};
}

}  // namespace keyshape::train
