#include "datasets/Associate.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

#include "datasets/Error.hpp"

namespace keyshape {

std::vector<std::pair<int, int>> AssociateByTimestamp(const std::vector<double>& first, const std::vector<double>& second,
                                                      double max_difference_s) {
  KS_THROW_UNLESS(max_difference_s > 0, max_difference_s);
  // Sort `second` once so that each stamp of `first` only visits its candidates within the tolerance.
  std::vector<int> order(second.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return second[a] < second[b]; });
  std::vector<double> sorted;
  for (int i : order) sorted.push_back(second[i]);

  std::vector<std::tuple<double, int, int>> candidates;  // (difference, first index, second index)
  for (int i = 0; i < static_cast<int>(first.size()); ++i) {
    auto it = std::lower_bound(sorted.begin(), sorted.end(), first[i] - max_difference_s);
    for (; it != sorted.end() && *it < first[i] + max_difference_s; ++it) {
      const double difference = std::abs(first[i] - *it);
      if (difference < max_difference_s) candidates.emplace_back(difference, i, order[it - sorted.begin()]);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<bool> first_used(first.size(), false), second_used(second.size(), false);
  std::vector<std::pair<int, int>> matches;
  for (const auto& [difference, i, j] : candidates) {
    if (first_used[i] || second_used[j]) continue;
    first_used[i] = second_used[j] = true;
    matches.emplace_back(i, j);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

}  // namespace keyshape
