#pragma once
/// The object's part of the fused scene mesh closed into a solid: the largest piece kept, the bottom the table hid
/// capped with the table plane, the other holes filled (CGAL polygon mesh processing).

#include <cstdint>
#include <vector>

#include "datasets/Mesh.hpp"
#include "datasets/Settings.hpp"
#include "label/FreeSpace.hpp"
#include "label/Plane.hpp"

namespace keyshape::label {

struct CloseConfig {
  double cap_band_m = 0.012;  ///< the edge of the unseen bottom lies this close to the table ...
  double bottom_share = 0.6;  ///< ... along this share of it at least: there it is moved onto the table and capped
  /// A filled hole's new vertex that a camera saw through (FreeSpaceConfig) is carved into the solid until none
  /// does; `free_space.tolerance_m` 0: fills stay where the fairing put them.
  FreeSpaceConfig free_space;

  /// Every setting once (datasets/Settings.hpp).
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "close.cap_band_m", .added_later = true}, c.cap_band_m);
    v(Setting{.key = "close.bottom_share", .added_later = true}, c.bottom_share);
    v(Setting{.key = "close.free_space_tolerance_m",
              .flag = "--free-space-tolerance",
              .help = "A hole's fill never lies where a camera saw a reading farther than this (m) past it: carved "
                      "into the solid (0: off)",
              .check = SettingCheck::kNonNegative},
      c.free_space.tolerance_m);
    v(Setting{.key = "close.free_space_margin_px"}, c.free_space.margin_px);
  }
};

struct ClosedObject {
  TriangleMesh mesh;            ///< closed, outward-facing, vertex colours kept (new vertices: their hole's colour)
  std::vector<uint8_t> filled;  ///< per triangle: 1 where hole filling or the bottom cap made it
  int pieces_dropped = 0;       ///< connected pieces other than the largest
  int holes_filled = 0;         ///< other than the bottom
  int bottom_caps = 0;          ///< holes at the table capped flat
  int carved_vertices = 0;      ///< fill vertices a camera saw through, moved back to the space no ray passed
  bool closed = false;

  /// The triangles the scan saw (all but the filled ones), on the same vertices.
  TriangleMesh Observed() const;
};

/// Throws std::runtime_error when `part_world` has no triangles. With `free_space`, no hole's fill lies where its
/// cameras saw through (the bottom's cap lies on the table, which no camera sees through).
ClosedObject CloseObject(const TriangleMesh& part_world, const Plane& table, const CloseConfig& config = {},
                         const SeenFreeSpace* free_space = nullptr);

}  // namespace keyshape::label
