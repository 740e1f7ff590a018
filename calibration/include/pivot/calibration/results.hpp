#pragma once
// What every calibration report lists per parameter: shared by the sphere
// fit (calibrate.hpp), which names its parameters, and the distance-based
// calibration of the hybrid machine (distance.hpp), which numbers them.

#include <string>

namespace pivot::calib {

/// One fitted parameter.
struct ParameterResult {
  std::string name, unit, meaning;  ///< calibrate: "b_pivot.x", "mm", ...; distance: empty (see index)
  double value = 0.0;               ///< calibrate: the value; distance: deviation from nominal, file units
  double sigma = 0.0;               ///< distance: file units, 0 when not estimated; sandwich estimate (distances
                                    ///< sharing a pose have correlated errors)
  int index = -1;                   ///< distance: the parameter's number (kin::hybrid::Params), -1 otherwise
  double vif = 0.0;                 ///< distance: variance inflation factor
  bool estimated = false;           ///< distance: it was estimated (not held at nominal)
};

/// A parameter the data cannot determine, and why.
struct NotIdentifiable {
  std::string name;    ///< calibrate: the parameter's name; distance: empty (see index)
  std::string reason;  ///< e.g. "in the span of SX SY SZ EX0C (1-R^2 = 3e-15)"
  int index = -1;      ///< distance: the parameter's number, -1 otherwise
};

}  // namespace pivot::calib
