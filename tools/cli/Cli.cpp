#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

#include "datasets/Text.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {

Eigen::AlignedBox3d ParseBox(const std::string& flag, const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  for (std::string token; std::getline(in, token, ',');) {
    const auto value = ParseDouble(token);
    if (!value || !std::isfinite(*value)) throw UsageError(flag + ": \"" + token + "\" is not a number");
    values.push_back(*value);
  }
  if (values.size() != 6) throw UsageError(flag + " needs six numbers x0,y0,z0,x1,y1,z1, got " + text);
  const Eigen::Vector3d low(values[0], values[1], values[2]), high(values[3], values[4], values[5]);
  if (!(low.array() < high.array()).all()) throw UsageError(flag + " needs x0 < x1, y0 < y1, z0 < z1, got " + text);
  return {low, high};
}

Progress::Progress(std::string label) : label_(std::move(label)), terminal_(::isatty(STDERR_FILENO) == 1) {}

Progress::~Progress() {
  if (terminal_ && drawn_) std::fputc('\n', stderr);
}

void Progress::operator()(int done, int total) {
  if (total <= 0) return;
  if (terminal_) {
    const auto now = std::chrono::steady_clock::now();
    if (done < total && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(static_cast<long>(kWidth) * done / total);
    std::fprintf(stderr, "\r%s [%s%s] %d/%d", label_.c_str(), std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, '.').c_str(), done, total);
    drawn_ = true;
  } else {
    const int tenth = static_cast<int>(10L * done / total);
    if (tenth == last_tenth_) return;
    last_tenth_ = tenth;
    std::fprintf(stderr, "%s: %d/%d (%d%%)\n", label_.c_str(), done, total, 10 * tenth);
  }
  std::fflush(stderr);
}

}  // namespace keyshape::cli
