#pragma once
// What the controller is connected to besides the axes, as interfaces so the
// interpreter does not know how they are simulated: the skip signal of a
// touch probe (G31) and the external output device (POPEN / DPRNT / PCLOS).
// tools/ attaches a virtual probe against artefacts (probing/) and a file.

#include <optional>
#include <string>
#include <vector>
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
  virtual void open() = 0;                        // POPEN
  virtual void print_line(std::string_view) = 0;  // DPRNT, one line without terminator
  virtual void close() = 0;                       // PCLOS
};

/// Where subprograms live (M98 P / G65 P / M198): asked for a program the
/// calling file does not contain. The answer is a file that holds O<number>
/// (or whose whole text is that program); the controller indexes it once.
class ProgramLibrary {
 public:
  virtual ~ProgramLibrary() = default;
  /// The file for program `number`, or nullopt if there is none.
  virtual std::optional<std::string> find(long number) = 0;
};

/// The default library: in each folder in turn (the main program's folder,
/// then `path`) the files O<nnnn>.nc, O<nnnn>.NC, O<nnnn>, O<n>.nc, <n>.nc.
class FileProgramLibrary final : public ProgramLibrary {
 public:
  FileProgramLibrary() = default;
  explicit FileProgramLibrary(std::vector<std::string> folders) : folders_(std::move(folders)) {}
  void set_folders(std::vector<std::string> folders) { folders_ = std::move(folders); }
  std::optional<std::string> find(long number) override;

 private:
  std::vector<std::string> folders_;
};

}  // namespace pivot::interp
