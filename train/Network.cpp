#include "train/internal/Network.hpp"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <sstream>

#include "datasets/Error.hpp"

namespace keyshape::train {
namespace {

int Channels(const NetworkConfig& c, int level) { return c.width << level; }
int Groups(int channels) { return std::max(1, channels / 4); }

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
}

std::string NetworkSource(const NetworkConfig& c) {
  std::ostringstream s;
  s << "def unit(self, x: Tensor, w: Tensor, b: Tensor, gw: Tensor, gb: Tensor, groups: int) -> Tensor:\n"
       "    x = torch.conv3d(x, w, b, [1, 1, 1], [1, 1, 1])\n"
       "    return torch.relu(torch.group_norm(x, groups, gw, gb, 1e-05, False))\n\n";
  s << "def forward(self, partial: Tensor) -> Tuple[Tensor, Tensor, Tensor]:\n"
       "    n = partial.size(0)\n"
       "    if n == 1:\n"
       "        # libtorch 1.13 convolves a batch of one on a slow path: 130 ms against 8 ms a sample at 32^3, 2 cores\n"
       "        partial = torch.cat([partial, partial], 0)\n"
       "    x = torch.stack([torch.eq(partial, 1), torch.eq(partial, 2)], 1).float()\n";
  for (int l = 0; l < c.levels; ++l) {
    const std::string in = l == 0 ? "x" : "torch.max_pool3d(e" + std::to_string(l - 1) + ", [2, 2, 2], [2, 2, 2])";
    const std::string n = "enc" + std::to_string(l);
    s << "    e" << l << " = self.unit(self.unit(" << in << ", " << UnitArgs(n + "a", Channels(c, l)) << "), "
      << UnitArgs(n + "b", Channels(c, l)) << ")\n";
  }
  s << "    d = e" << c.levels - 1 << "\n";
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
  }
  s << "    occupancy = torch.conv3d(d, self.occ_w, self.occ_b).squeeze(1)\n"
       "    heat = torch.conv3d(d, self.kp_w, self.kp_b).flatten(2)\n"
       "    keypoints = torch.matmul(torch.softmax(heat, 2), self.centres)\n"
       "    pooled = torch.mean(e"
    << c.levels - 1
    << ", [2, 3, 4])\n"
       "    valid = torch.matmul(pooled, self.valid_w.t()) + self.valid_b\n"
       "    return (occupancy[:n], keypoints[:n], valid[:n])\n";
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
    conv(n + "a", l == 0 ? 2 : Channels(c, l - 1), Channels(c, l), 3, true);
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
  conv("occ", c.width, 1, 1, false);
  conv("kp", c.width, c.keypoints, 1, false);
  add("valid_w", uniform({c.keypoints, Channels(c, c.levels - 1)}, Channels(c, c.levels - 1)));
  add("valid_b", uniform({c.keypoints}, Channels(c, c.levels - 1)));
  // Voxel centres in the grid frame, [R^3, 3] in the arrays' C order ([i, j, k] along x, y, z).
  const int R = c.resolution;
  const torch::Tensor axis = (torch::arange(R, torch::kFloat32) + 0.5f) * static_cast<float>(c.extent_m / R);
  const auto mesh = torch::meshgrid({axis, axis, axis}, "ij");
  module.register_buffer("centres", torch::stack({mesh[0].flatten(), mesh[1].flatten(), mesh[2].flatten()}, 1));
  module.register_attribute("training", c10::BoolType::get(), true);
  module.define(NetworkSource(c));
  return module;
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

NetworkOutput RunNetwork(torch::jit::Module& module, const torch::Tensor& partial) {
  const auto tuple = module.forward({partial}).toTuple();
  return {tuple->elements()[0].toTensor(), tuple->elements()[1].toTensor(), tuple->elements()[2].toTensor()};
}

}  // namespace keyshape::train
