#include "train/internal/Distributed.hpp"

#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <optional>
#include <stdexcept>

// TorchConfig.cmake defines USE_C10D_GLOO for a LibTorch built with Gloo (Debian's is), which declares its classes.
#ifndef USE_C10D_GLOO
#error "keyshape train's data-parallel runs need a LibTorch built with Gloo (USE_C10D_GLOO)"
#endif
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "datasets/Error.hpp"
#include "datasets/Text.hpp"

namespace keyshape::train {
namespace {

using Milliseconds = std::chrono::milliseconds;
constexpr Milliseconds kBeatInterval{500};
constexpr Milliseconds kSilence{2500};  // a rank whose heartbeat stands still this long has stopped

std::optional<std::string> Env(const char* name) {
  const char* value = std::getenv(name);
  if (value == nullptr || *value == '\0') return std::nullopt;
  return std::string(value);
}

int EnvInt(const char* name, int fallback, int lowest) {
  const auto text = Env(name);
  if (!text) return fallback;
  int value = 0;
  const auto [end, error] = std::from_chars(text->data(), text->data() + text->size(), value);
  if (error != std::errc() || end != text->data() + text->size() || value < lowest) {
    throw std::invalid_argument(std::string("environment variable ") + name + "=" + *text + ": not an integer >= " +
                                std::to_string(lowest));
  }
  return value;
}

Milliseconds Timeout(const DistributedConfig& c) { return Milliseconds(static_cast<int64_t>(c.timeout_s * 1e3)); }

/// A connection to the rendezvous store. `join`: one of the ranks' own connections, counted in by the server, which
/// waits for all of them (else an extra connection, as the heartbeat's).
c10::intrusive_ptr<c10d::Store> Connect(const DistributedConfig& c, bool server, bool join) {
  c10d::TCPStoreOptions options;
  options.port = static_cast<uint16_t>(c.master_port);
  options.isServer = server;
  if (join) options.numWorkers = c.world_size;
  options.waitWorkers = join;
  options.timeout = Timeout(c);
  auto store = c10::make_intrusive<c10d::TCPStore>(c.master_addr, options);
  return c10::make_intrusive<c10d::PrefixStore>("keyshape/attempt_" + std::to_string(c.restart_count), store);
}

std::vector<uint8_t> Bytes(const std::string& text) { return {text.begin(), text.end()}; }

std::string Key(const char* kind, int rank) { return std::string(kind) + "/" + std::to_string(rank); }

std::string Where(const DistributedConfig& c) { return c.master_addr + ":" + std::to_string(c.master_port); }

/// "rank R of W": how this rank's errors begin.
std::string Me(const DistributedConfig& c) {
  return "rank " + std::to_string(c.rank) + " of " + std::to_string(c.world_size);
}

/// An exception's message on one line: c10's without its C++ backtrace.
std::string Message(const std::exception& error) {
  const auto* c10_error = dynamic_cast<const c10::Error*>(&error);
  std::string text = c10_error ? c10_error->what_without_backtrace() : error.what();
  if (const size_t end = text.find('\n'); end != std::string::npos) text.resize(end);
  return text;
}

}  // namespace

void DistributedConfig::Validate() const {
  KS_THROW_UNLESS(world_size >= 1 && rank >= 0 && rank < world_size, rank, world_size);
  KS_THROW_UNLESS(local_world_size >= 1 && local_rank >= 0 && local_rank < local_world_size, local_rank,
                  local_world_size);
  KS_THROW_UNLESS(std::isfinite(timeout_s) && timeout_s > 0, timeout_s);
  if (Distributed()) {
    KS_THROW_UNLESS(!master_addr.empty(), "a run of several ranks needs MASTER_ADDR");
    KS_THROW_UNLESS(master_port > 0 && master_port < 65536, master_port);
  }
}

DistributedConfig DistributedFromEnvironment() {
  DistributedConfig c;
  const auto world = Env("WORLD_SIZE"), rank = Env("RANK");
  if (!world && !rank) return c;
  if (!world || !rank) {
    throw std::invalid_argument(std::string("environment variable ") + (world ? "RANK" : "WORLD_SIZE") +
                                " is not set, but " + (world ? "WORLD_SIZE" : "RANK") +
                                " is: a data-parallel run needs both (torchrun sets them)");
  }
  c.world_size = EnvInt("WORLD_SIZE", 1, 1);
  c.rank = EnvInt("RANK", 0, 0);
  if (c.rank >= c.world_size) {
    throw std::invalid_argument("environment variable RANK=" + std::to_string(c.rank) + ": not below WORLD_SIZE=" +
                                std::to_string(c.world_size));
  }
  c.local_world_size = EnvInt("LOCAL_WORLD_SIZE", 1, 1);
  c.local_rank = EnvInt("LOCAL_RANK", 0, 0);
  if (c.local_rank >= c.local_world_size) {
    throw std::invalid_argument("environment variable LOCAL_RANK=" + std::to_string(c.local_rank) +
                                ": not below LOCAL_WORLD_SIZE=" + std::to_string(c.local_world_size));
  }
  if (c.world_size > 1) {
    const auto addr = Env("MASTER_ADDR");
    if (!addr) throw std::invalid_argument("environment variable MASTER_ADDR is not set: rank 0's host name or address");
    c.master_addr = *addr;
    if (!Env("MASTER_PORT")) throw std::invalid_argument("environment variable MASTER_PORT is not set: a free TCP port");
    c.master_port = EnvInt("MASTER_PORT", 29500, 1);
    if (c.master_port > 65535) throw std::invalid_argument("environment variable MASTER_PORT: above 65535");
  }
  c.agent_store = Env("TORCHELASTIC_USE_AGENT_STORE").value_or("") == "True";
  c.restart_count = EnvInt("TORCHELASTIC_RESTART_COUNT", 0, 0);
  c.socket_interface = Env("GLOO_SOCKET_IFNAME").value_or("");
  return c;
}

Communicator::Communicator(const DistributedConfig& config) : config_(config) {
  config_.Validate();
  if (!config_.Distributed()) return;
  const std::string me = Me(config_);
  // Gloo sends with writev, which raises SIGPIPE when the peer rank is gone, and SIGPIPE's default ends the process
  // without a word. Ignored, the send fails with EPIPE, Gloo throws, and the error names the stopped rank. (Python
  // ignores SIGPIPE at start-up, so PyTorch's ranks under torchrun never see it.)
  std::signal(SIGPIPE, SIG_IGN);
  try {
    store_ = Connect(config_, config_.rank == 0 && !config_.agent_store, !config_.agent_store);
  } catch (const std::exception& error) {
    throw std::runtime_error(me + ": the rendezvous at " + Where(config_) + " (MASTER_ADDR:MASTER_PORT) failed" +
                             (config_.rank == 0 ? " (did every rank start?)" : " (is rank 0 running?)") + ": " +
                             Message(error));
  }
  auto options = c10d::ProcessGroupGloo::Options::create(Timeout(config_));
  if (!config_.socket_interface.empty()) {
    options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(config_.socket_interface));
  } else {
    // On one machine (a loopback master) Gloo binds the loopback address; else the address of this host's name.
    const bool loopback = config_.master_addr == "localhost" || config_.master_addr.rfind("127.", 0) == 0;
    options->devices.push_back(loopback ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                        : c10d::ProcessGroupGloo::createDefaultDevice());
  }
  options->threads = 2;
  try {
    group_ = c10::make_intrusive<c10d::ProcessGroupGloo>(store_, config_.rank, config_.world_size, options);
  } catch (const std::exception& error) {
    throw std::runtime_error(me + ": the ranks did not all join the group at " + Where(config_) + " within " +
                             "--dist-timeout " + FormatDouble(config_.timeout_s) + " s (did all " +
                             std::to_string(config_.world_size) + " start, with the same MASTER_ADDR and " +
                             "MASTER_PORT?): " + Message(error));
  }
  heartbeat_ = std::thread([this] { Beat(); });
}

Communicator::~Communicator() {
  stop_ = true;
  if (heartbeat_.joinable()) heartbeat_.join();
}

void Communicator::Beat() {
  // Its own connection: the main thread's store client is busy inside a failing collective when it matters.
  c10::intrusive_ptr<c10d::Store> store;
  try {
    store = Connect(config_, false, false);
    while (!stop_) {
      store->add(Key("beat", config_.rank), 1);
      std::this_thread::sleep_for(kBeatInterval);
    }
  } catch (const std::exception&) {
    // The store is gone (rank 0 finished or died): the main thread finds out at its next collective.
  }
}

void Communicator::ReportFailure(const std::string& message) noexcept {
  if (!store_) return;
  try {
    store_->set(Key("failed", config_.rank), Bytes(message));
    // Leave the group: the others' collectives fail at once. The rank that serves the store keeps it up while they
    // read why.
    group_.reset();
    if (config_.rank == 0 && !config_.agent_store) std::this_thread::sleep_for(kSilence + kBeatInterval * 2);
  } catch (...) {
  }
}

void Communicator::Fail(const std::string& what, const std::exception& error) {
  const std::string me = Me(config_);
  std::string cause;
  try {
    std::vector<int64_t> before(config_.world_size, 0);
    for (int r = 0; r < config_.world_size; ++r) {
      if (r == config_.rank) continue;
      if (store_->check({Key("failed", r)})) {
        const std::vector<uint8_t> message = store_->get(Key("failed", r));
        cause += (cause.empty() ? "" : "; ") + ("rank " + std::to_string(r) + " failed: ") +
                 std::string(message.begin(), message.end());
      }
      before[r] = store_->add(Key("beat", r), 0);
    }
    if (cause.empty()) {
      std::this_thread::sleep_for(kSilence);
      for (int r = 0; r < config_.world_size; ++r) {
        if (r != config_.rank && store_->add(Key("beat", r), 0) == before[r]) {
          cause += (cause.empty() ? "" : ", ") + ("rank " + std::to_string(r));
        }
      }
      if (!cause.empty()) cause += " stopped (its heartbeat stands still: killed, crashed or hung)";
    }
  } catch (const std::exception&) {
    cause = config_.agent_store ? "torchrun's agent, which serves the rendezvous store, is gone"
                                : "rank 0 stopped (the rendezvous store it serves at " + Where(config_) + " is gone)";
  }
  if (cause.empty()) cause = "no rank is seen to have stopped";
  throw CollectiveError(me + ": " + what + " failed: " + cause +
                           ". Rerun every rank with --resume to continue from the last checkpoint. (c10d: " +
                           Message(error) + ")");
}

void Communicator::InPlace(const std::vector<torch::Tensor>& tensors, const std::string& what,
                           const std::function<c10::intrusive_ptr<c10d::Work>(std::vector<torch::Tensor>&)>& op) {
  if (!group_ || tensors.empty()) return;
  torch::NoGradGuard no_grad;
  // One flat float64 buffer on the CPU (Gloo's CPU path; CUDA tensors are staged through the host).
  std::vector<torch::Tensor> flat;
  for (const auto& t : tensors) flat.push_back(t.detach().reshape({-1}).to(torch::kCPU, torch::kFloat64));
  std::vector<torch::Tensor> buffer{torch::cat(flat)};
  try {
    op(buffer)->wait(Timeout(config_));
  } catch (const std::exception& error) {
    Fail(what, error);
  }
  int64_t offset = 0;
  for (const auto& t : tensors) {
    const int64_t n = t.numel();
    t.copy_(buffer[0].narrow(0, offset, n).reshape(t.sizes()));
    offset += n;
  }
}

void Communicator::AllReduceSum(const std::vector<torch::Tensor>& tensors, const std::string& what) {
  InPlace(tensors, what, [this](std::vector<torch::Tensor>& buffer) { return group_->allreduce(buffer); });
}

void Communicator::Broadcast(const std::vector<torch::Tensor>& tensors, const std::string& what) {
  InPlace(tensors, what, [this](std::vector<torch::Tensor>& buffer) { return group_->broadcast(buffer); });
}

void Communicator::Barrier(const std::string& what) {
  if (!group_) return;
  try {
    group_->barrier()->wait(Timeout(config_));
  } catch (const std::exception& error) {
    Fail(what, error);
  }
}

}  // namespace keyshape::train
