#pragma once
// Output files that appear whole or not at all: data is streamed into a
// temporary file beside the target and renamed over it on commit(); a file
// never committed is removed (so an alarm never leaves a partial trace).

#include <cstdio>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <string_view>

#include "pivot/sim/trace.hpp"

namespace pivot::app {

/// Remove the AtomicOutput being written when the process gets SIGINT,
/// SIGTERM or SIGHUP (then die of the signal as usual). Call once from main.
void install_interrupt_cleanup();

// The one JSON writer of pivot's reports (state, errormap, calibrate,
// axis-track).

/// `s` as a JSON string literal (quotes, backslashes and control characters
/// escaped; \n and \t by name).
std::string json_string(const std::string& s);
/// A JSON number with `decimals` fixed decimals. JSON has no NaN or
/// infinity: a non-finite value is written as null, never as nan / inf. A
/// value that rounds to zero is written without a minus sign.
std::string json_fixed(double v, int decimals);
/// A JSON number with `digits` significant digits (%g); null when not
/// finite; no minus sign on zero.
std::string json_general(double v, int digits = 6);

class AtomicOutput : public sim::TextSink {
 public:
  AtomicOutput() = default;
  ~AtomicOutput();
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  /// Open a temporary file next to `target`; false with `error` set on failure.
  bool open(const std::filesystem::path& target, std::string& error);
  bool is_open() const { return file_ != nullptr; }
  void write(std::string_view s) override;
  bool failed() const override { return failed_; }
  /// fsync and rename into place; false with `error` set on failure.
  bool commit(std::string& error);
  /// Remove the temporary file (also done by the destructor if not committed).
  void abandon();

 private:
  std::FILE* file_ = nullptr;
  std::filesystem::path target_, temp_;
  bool failed_ = false;
  int errno_ = 0;
  int slot_ = -1;  // the interrupt handler's record of temp_ (output.cpp), -1: none
};

/// The whole of `text` into `target` through an AtomicOutput; on failure
/// `target: error: ...` on `err` and false (the old file stays).
bool write_output_file(const std::filesystem::path& target, std::string_view text, std::ostream& err);

}  // namespace pivot::app
