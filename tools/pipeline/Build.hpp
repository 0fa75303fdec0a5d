#pragma once
/// `keyshape dataset build`: reconstruct + label + voxelize for every scan of a folder into one dataset, several scans
/// at once, a failed scan recorded and skipped, resumable after an interruption, and shardable across machines.

#include <filesystem>
#include <string>
#include <vector>

#include "datasets/Progress.hpp"
#include "label/Label.hpp"
#include "reconstruct/Reconstruct.hpp"
#include "voxelize/Voxelize.hpp"

namespace keyshape::pipeline {

struct BuildConfig {
  reconstruct::ReconstructConfig reconstruct;
  label::LabelConfig label;
  voxelize::VoxelizeConfig voxelize;
  int jobs = 0;             ///< scans at once; 0: one per core (each stage then runs on one thread)
  int shard = 0;            ///< this process's shard ...
  int shards = 1;           ///< ... of this many: scans whose sorted position modulo `shards` is `shard`

  /// Every setting once (datasets/Settings.hpp): the stages' settings shape a scan's samples, and their fingerprint
  /// (FingerprintText) is the scan's stamp; how the work is spread does not.
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    c.reconstruct.Visit(v);
    c.label.Visit(v);
    c.voxelize.Visit(v);
    v(Setting{.key = "jobs",
              .flag = "--jobs",
              .help = "Scans at once (0: one per core)",
              .check = SettingCheck::kNonNegative,
              .fingerprint = false,
              .show_default = false},
      c.jobs);
    v(Setting{.key = "shard", .fingerprint = false}, c.shard);
    v(Setting{.key = "shards", .fingerprint = false}, c.shards);
  }
};

struct BuildResult {
  int scans = 0;        ///< in this shard
  int built = 0;        ///< made into samples now
  int up_to_date = 0;   ///< done by an earlier run with the same settings
  int failed = 0;       ///< recorded in dataset.json with the reason
  int samples = 0;      ///< in the dataset after the run
};

/// A scan's stamp (out/build/SCAN.done): the fingerprint of what shapes its samples, BuildConfig's settings.
std::string ScanStamp(const BuildConfig& config);

/// The scans of `folder`: its subfolders with a scan.json, by name; "<name>_background" folders are the empty-scene
/// scans of "<name>", not scans of their own.
std::vector<std::filesystem::path> ListScans(const std::filesystem::path& folder);

/// Builds (or resumes) the dataset at `out`. A scan is done when its samples are in dataset.json and its stamp
/// (out/build/SCAN.done, the settings' fingerprint) matches; anything else is redone from its scan folder, whose
/// recon/ and label/ are rewritten. The same scans and settings give the same dataset, interrupted or not.
BuildResult BuildDataset(const std::filesystem::path& scans, const std::filesystem::path& out, const BuildConfig& config,
                         const ProgressCallback& progress = {});

}  // namespace keyshape::pipeline
