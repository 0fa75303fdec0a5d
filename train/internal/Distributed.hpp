#pragma once
/// The collectives of data-parallel training, over PyTorch's c10d runtime: a TCPStore for the rendezvous (served by
/// rank 0, or by torchrun's agent) and a Gloo process group for the sums. One process: every call is a no-op.
///
/// A rank that dies or hangs must not leave the others waiting forever: every collective has the run's timeout,
/// each rank beats a heartbeat in the store from a thread of its own, and a failed collective names the rank that
/// stopped (its heartbeat stands still, or it left the reason it failed) in the error it throws.

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <torch/csrc/distributed/c10d/ProcessGroup.hpp>
#include <torch/csrc/distributed/c10d/Store.hpp>
#include <torch/torch.h>

#include "train/Train.hpp"

namespace keyshape::train {

/// A collective failed because another rank stopped: the error names it (this rank is not the cause).
class CollectiveError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Communicator {
 public:
  /// Joins the group (blocks until every rank has, or the timeout). Throws std::runtime_error naming the address.
  explicit Communicator(const DistributedConfig& config);
  ~Communicator();
  Communicator(const Communicator&) = delete;
  Communicator& operator=(const Communicator&) = delete;

  int rank() const { return config_.rank; }
  int size() const { return config_.world_size; }

  /// Sums `tensors` (any device, float or double) over the ranks, in place, in one collective.
  void AllReduceSum(const std::vector<torch::Tensor>& tensors, const std::string& what);
  /// Copies rank 0's `tensors` into every rank's, in place.
  void Broadcast(const std::vector<torch::Tensor>& tensors, const std::string& what);
  /// Waits until every rank is here.
  void Barrier(const std::string& what);
  /// Leaves this rank's error in the store for the others to name (best effort: the store may be gone).
  void ReportFailure(const std::string& message) noexcept;

 private:
  /// Runs `op` on one flat buffer of `tensors` and copies the result back into them.
  void InPlace(const std::vector<torch::Tensor>& tensors, const std::string& what,
               const std::function<c10::intrusive_ptr<c10d::Work>(std::vector<torch::Tensor>&)>& op);
  [[noreturn]] void Fail(const std::string& what, const std::exception& error);
  void Beat();

  DistributedConfig config_;
  c10::intrusive_ptr<c10d::Store> store_;
  c10::intrusive_ptr<c10d::ProcessGroup> group_;
  std::atomic<bool> stop_{false};
  std::thread heartbeat_;
};

}  // namespace keyshape::train
