#pragma once
// One units header for the whole project: degrees <-> radians (double and
// long double), and the 2 pi every angle reduction uses. Values are the
// correctly rounded ones (std::numbers), so the conversions agree with the
// copies they replaced bit for bit (180 / pi and pi / 180 in double).

#include <numbers>

namespace pivot::kin::units {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;
inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;
/// For Macro B's long-double trigonometry (offsets, interpreter).
inline constexpr long double kRadPerDegL = std::numbers::pi_v<long double> / 180.0L;
inline constexpr long double kDegPerRadL = 180.0L / std::numbers::pi_v<long double>;

constexpr double deg_to_rad(double deg) { return deg * kRadPerDeg; }
constexpr double rad_to_deg(double rad) { return rad * kDegPerRad; }

}  // namespace pivot::kin::units
