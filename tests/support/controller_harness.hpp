#pragma once
// For tests that run NC text through interp::Controller in-process: a sink
// that keeps every motion, the shipped machines (machines/*.yaml) loaded once
// by name, and (interp::make_store) an empty offsets store with a machine's
// axes.

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "pivot/interp/controller.hpp"
#include "pivot/machines/config.hpp"

namespace pivot::test {

struct Recorder : interp::MotionSink {
  std::vector<interp::Motion> motions;
  void on_motion(const interp::Motion& m) override { motions.push_back(m); }
};

#ifdef PIVOT_SOURCE_DIR
/// A shipped machine by name, loaded once per test binary.
inline const machines::MachineConfig& machine(const std::string& name) {
  static std::map<std::string, machines::MachineConfig> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    machines::LoadResult r = machines::load(std::string(PIVOT_SOURCE_DIR) + "/machines/" + name + ".yaml");
    if (!r.config) throw std::runtime_error("cannot load machine " + name);
    it = cache.emplace(name, *r.config).first;
  }
  return it->second;
}
#endif

/// An empty offsets store with the axes of a machine (interp::make_store).
using interp::make_store;

}  // namespace pivot::test
