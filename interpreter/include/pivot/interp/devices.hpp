#pragma once
// What the controller is connected to besides the axes, as interfaces so the
// interpreter does not know how they are simulated: the skip signal of a
// touch probe (G31) and the external output device (POPEN / DPRNT / PCLOS).
// tools/ attaches a virtual probe against artefacts (probing/) and a file.

#include <optional>
#include <string_view>

#include "pivot/interp/motion.hpp"

namespace pivot::interp {

class SkipSensor {
 public:
  virtual ~SkipSensor() = default;
  /// The fraction u in [0, 1] of the G31 move `m` (linear in every axis,
  /// rotary axes standing still) at which the skip signal comes on, or
  /// nullopt when it stays off for the whole move.
  virtual std::optional<double> trigger(const Motion& m) = 0;
};

class PrintDevice {
 public:
  virtual ~PrintDevice() = default;
  virtual void open() = 0;                       // POPEN
  virtual void print_line(std::string_view) = 0; // DPRNT, one line without terminator
  virtual void close() = 0;                      // PCLOS
};

}  // namespace pivot::interp
