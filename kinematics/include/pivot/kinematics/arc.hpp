#pragma once
// Circular interpolation by radius (Fanuc G02/G03 R): the centre of the arc
// through two points of a plane. One routine for the interpreter and the
// post-processor. Plane coordinates (a, b) are right-handed about the plane
// normal (G17: X Y, G18: Z X, G19: Y Z), so "counter-clockwise" (G03) turns
// from +a towards +b. Lengths in mm.

#include <Eigen/Core>

namespace pivot::kin {

enum class ArcDirection { Cw, Ccw };  // G02, G03

enum class ArcStatus {
  Ok,
  SamePoint,      ///< start == end: an R arc to its own start point is no motion (Fanuc)
  RadiusTooSmall  ///< |r| shorter than half the chord beyond the tolerance
};

struct ArcCentre {
  ArcStatus status = ArcStatus::Ok;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  ///< valid when status == Ok
  double chord_mm = 0.0;                             ///< |end - start|
};

/// The centre of the arc from `start` to `end` with signed radius `r`:
/// r > 0 the arc of at most 180 deg, r < 0 the one of at least 180 deg
/// (Fanuc's R sign). A radius shorter than half the chord is accepted (the
/// centre then sits on the chord's midpoint) while r^2 - chord^2/4 >=
/// -tolerance_mm * |r|, i.e. while |r| is short by less than about
/// tolerance_mm / 2 (No. 3410 arc tolerance); beyond, RadiusTooSmall.
ArcCentre arc_centre_from_radius(const Eigen::Vector2d& start, const Eigen::Vector2d& end, double r,
                                 ArcDirection direction, double tolerance_mm);

}  // namespace pivot::kin
