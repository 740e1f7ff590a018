#include "pivot/kinematics/arc.hpp"

#include <algorithm>
#include <cmath>

namespace pivot::kin {

ArcCentre arc_centre_from_radius(const Eigen::Vector2d& start, const Eigen::Vector2d& end, double r,
                                 ArcDirection direction, double tolerance_mm) {
  ArcCentre out;
  const double dx = end.x() - start.x(), dy = end.y() - start.y();
  out.chord_mm = std::hypot(dx, dy);
  const double d = out.chord_mm;
  if (d < 1e-12) {
    out.status = ArcStatus::SamePoint;
    return out;
  }
  const double h2 = r * r - 0.25 * d * d;
  if (h2 < -tolerance_mm * std::abs(r)) {
    out.status = ArcStatus::RadiusTooSmall;
    return out;
  }
  const double h = std::sqrt(std::max(0.0, h2));
  // The centre lies on the chord's perpendicular bisector: left of the chord
  // (seen from start to end) for a short CCW arc, right for a short CW arc;
  // a negative R takes the other side (the long arc).
  const double side = (direction == ArcDirection::Ccw ? 1.0 : -1.0) * (r < 0 ? -1.0 : 1.0);
  out.centre = Eigen::Vector2d(0.5 * (start.x() + end.x()) + side * h * (-dy / d),
                               0.5 * (start.y() + end.y()) + side * h * (dx / d));
  return out;
}

}  // namespace pivot::kin
