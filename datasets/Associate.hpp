#pragma once
/// Timestamp association as TUM RGB-D's associate.py does it.

#include <utility>
#include <vector>

namespace keyshape {

/// Pairs stamps of `first` with stamps of `second` (both in seconds) whose difference is below
/// `max_difference_s`: candidate pairs are taken greedily in order of increasing difference, each stamp
/// used at most once, exactly as associate.py. Returns (index in first, index in second), sorted by first.
std::vector<std::pair<int, int>> AssociateByTimestamp(const std::vector<double>& first, const std::vector<double>& second,
                                                      double max_difference_s);

}  // namespace keyshape
