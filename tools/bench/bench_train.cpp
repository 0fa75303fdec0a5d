// Training and inference speed of the shape completer on this machine's CPU cores: samples/s of a training step
// (forward, loss, backward, Adam) at a batch size, and ms per sample of inference at batch 1 and 8, for the default
// network and variants (width, transposed-convolution upsampling).
//   build/bench/bench_train [--threads T] [--steps N]

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include <torch/torch.h>

#include "train/internal/Network.hpp"

namespace {

using keyshape::train::NetworkConfig;
double Seconds(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

void Measure(const std::string& name, const NetworkConfig& config, int batch, int steps) {
  torch::jit::Module net = keyshape::train::MakeNetwork(config);
  auto params = keyshape::train::Parameters(net);
  torch::optim::Adam optimizer(params, torch::optim::AdamOptions(1e-3));
  const int R = config.resolution;
  const torch::Tensor partial = torch::randint(0, 3, {batch, R, R, R}).to(torch::kUInt8);
  const torch::Tensor target = (torch::rand({batch, R, R, R}) > 0.9).to(torch::kFloat32);
  auto step = [&] {
    const auto out = keyshape::train::RunNetwork(net, partial);
    const torch::Tensor loss =
        torch::binary_cross_entropy_with_logits(out.occupancy_logits, target) + out.keypoints.abs().mean();
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
  };
  step();  // oneDNN builds its primitives on the first call
  auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < steps; ++i) step();
  const double train_rate = steps * batch / Seconds(start);
  net.eval();
  torch::NoGradGuard no_grad;
  double infer_ms[2];
  for (const int b : {1, 8}) {
    const torch::Tensor x = partial.slice(0, 0, std::min(b, batch)).repeat({b / std::min(b, batch), 1, 1, 1});
    keyshape::train::RunNetwork(net, x);
    start = std::chrono::steady_clock::now();
    for (int i = 0; i < 5; ++i) keyshape::train::RunNetwork(net, x);
    infer_ms[b == 8] = 1e3 * Seconds(start) / 5 / b;
  }
  std::printf("%-34s %8lld params  train %6.1f samples/s (batch %d)  infer %6.1f ms/sample (batch 1), %6.1f (batch 8)\n",
              name.c_str(), static_cast<long long>(keyshape::train::ParameterCount(net)), train_rate, batch,
              infer_ms[0], infer_ms[1]);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  int threads = 0, steps = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--threads") == 0) threads = std::stoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--steps") == 0) steps = std::stoi(argv[i + 1]);
  }
  if (threads > 0) torch::set_num_threads(threads);
  std::printf("libtorch on %d threads, R=32\n", torch::get_num_threads());
  Measure("default (width 8, 4 levels, transposed)", {}, 8, steps);
  Measure("default, nearest + conv upsampling", {.transposed = false}, 8, steps);
  Measure("width 16, 3 levels, transposed", {.width = 16, .levels = 3}, 8, steps);
  Measure("width 16, 3 levels, nearest + conv", {.width = 16, .levels = 3, .transposed = false}, 8, steps);
  return 0;
}
