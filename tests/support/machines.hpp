#pragma once
// For tests that resolve machine names in-process (run_program, post_command,
// run_params) from any working directory: pivot's binary and libraries carry
// no source path (docs/tools.md, machine search order), so these tests pass
// the shipped machines/ folder through PIVOT_MACHINE_PATH unless the caller
// already set it.

#include <cstdlib>

namespace pivot::test {

#ifdef PIVOT_SOURCE_DIR
inline const bool kShippedMachinesOnPath = [] {
  ::setenv("PIVOT_MACHINE_PATH", PIVOT_SOURCE_DIR "/machines", 0);
  return true;
}();
#endif

}  // namespace pivot::test
