#pragma once

#include <functional>

namespace keyshape {

/// Called by long library jobs after each unit of work: (units done, units in all). The CLI draws it.
using ProgressCallback = std::function<void(int done, int total)>;

}  // namespace keyshape
