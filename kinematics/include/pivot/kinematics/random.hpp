#pragma once
// One seeded Gaussian for the whole project (synthetic calibration data,
// probe noise, test data): std::mt19937_64 (whose output sequence the C++
// standard fixes) and an own Box-Muller transform, so a seed gives the same
// numbers on every standard library. std::normal_distribution's algorithm is
// implementation-defined (libstdc++ and libc++ differ), so it is not used.

#include <cmath>
#include <random>

#include "pivot/kinematics/units.hpp"

namespace pivot::kin {

/// Uniform in (0, 1]: the top 53 bits of one draw, never 0 (log in Box-Muller).
inline double uniform_open0(std::mt19937_64& rng) {
  return (static_cast<double>(rng() >> 11) + 1.0) * (1.0 / 9007199254740992.0);
}

/// Standard-normal deviate by Box-Muller: two 53-bit uniforms per deviate,
/// the cosine branch only (no cached second deviate, so a draw is a pure
/// function of the generator state).
inline double standard_normal(std::mt19937_64& rng) {
  const double u1 = uniform_open0(rng);
  const double u2 = uniform_open0(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(units::kTwoPi * u2);
}

/// Normal deviate with mean `mean` and standard deviation `sigma`.
inline double normal(std::mt19937_64& rng, double mean, double sigma) { return mean + sigma * standard_normal(rng); }

}  // namespace pivot::kin
