#pragma once
/// The object's part of the fused scene mesh closed into a solid: the largest piece kept, the bottom the table hid
/// capped with the table plane, the other holes filled (CGAL polygon mesh processing).

#include <cstdint>
#include <vector>

#include "datasets/Mesh.hpp"
#include "datasets/Settings.hpp"
#include "label/Plane.hpp"

namespace keyshape::label {

struct CloseConfig {
  double cap_band_m = 0.012;  ///< the edge of the unseen bottom lies this close to the table ...
  double bottom_share = 0.6;  ///< ... along this share of it at least: there it is moved onto the table and capped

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
  }
};

struct ClosedObject {
  TriangleMesh mesh;            ///< closed, outward-facing, vertex colours kept (new vertices: their hole's colour)
  std::vector<uint8_t> filled;  ///< per triangle: 1 where hole filling or the bottom cap made it
  int pieces_dropped = 0;       ///< connected pieces other than the largest
  int holes_filled = 0;         ///< other than the bottom
  int bottom_caps = 0;          ///< holes at the table capped flat
  bool closed = false;

  /// The triangles the scan saw (all but the filled ones), on the same vertices.
  TriangleMesh Observed() const;
};

/// Throws std::runtime_error when `part_world` has no triangles.
ClosedObject CloseObject(const TriangleMesh& part_world, const Plane& table, const CloseConfig& config = {});

}  // namespace keyshape::label
