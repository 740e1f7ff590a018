#pragma once
// The four five-axis programming modes of SCIENCE.md §1, one encoding for
// the whole project: the interpreter's mode strategies, `pivot post`, the
// error-map experiment and the CLI all name a mode through this enum and its
// traits (no string compares or parallel enums elsewhere).
//
//   mode   Fanuc function                         belief model of the control
//   dpp    none (CAM computes joints, G54 pivot)  G54 point = both table rotary lines
//   rtdfo  G54.2 dynamic fixture offset           G54 point = both table rotary lines
//   rtcp   G43.4 / G43.5 tool centre point        P1970x page (No. 19700-)
//   tw     G68.2 / G53.1 tilted working plane     P1970x page (No. 19700-)

#include <array>
#include <optional>
#include <string_view>

namespace pivot::kin {

enum class ProgrammingMode { Dpp, Rtdfo, Rtcp, Tw };

/// What the controller believes about the rotary axes' lines in a mode.
enum class BeliefModel {
  G54Pivot,  ///< every table rotary line through the active work offset point (eq. 10)
  P1970x     ///< the rotary-axis parameter page (No. 19700-19714)
};

struct ProgrammingModeTraits {
  ProgrammingMode mode;
  std::string_view name;      ///< CLI / file name: "dpp", "rtdfo", "rtcp", "tw"
  std::string_view function;  ///< the Fanuc function, for reports
  BeliefModel belief;
  bool control_computes_joints;  ///< false only for DPP (the CAM system does)
};

inline constexpr std::array<ProgrammingModeTraits, 4> kProgrammingModes{{
    {ProgrammingMode::Dpp, "dpp", "direct postprocessing (G54 pivot)", BeliefModel::G54Pivot, false},
    {ProgrammingMode::Rtdfo, "rtdfo", "G54.2 dynamic fixture offset", BeliefModel::G54Pivot, true},
    {ProgrammingMode::Rtcp, "rtcp", "G43.4/G43.5 tool centre point", BeliefModel::P1970x, true},
    {ProgrammingMode::Tw, "tw", "G68.2/G53.1 tilted working plane", BeliefModel::P1970x, true},
}};

constexpr const ProgrammingModeTraits& traits(ProgrammingMode m) { return kProgrammingModes[static_cast<size_t>(m)]; }

constexpr std::string_view mode_name(ProgrammingMode m) { return traits(m).name; }

/// "dpp" -> Dpp ...; nullopt for anything else (case-sensitive, as the CLI).
constexpr std::optional<ProgrammingMode> parse_programming_mode(std::string_view s) {
  for (const ProgrammingModeTraits& t : kProgrammingModes)
    if (t.name == s) return t.mode;
  return std::nullopt;
}

/// "dpp, rtdfo, rtcp, tw" for messages and --help.
inline constexpr std::string_view kProgrammingModeList = "dpp, rtdfo, rtcp, tw";

}  // namespace pivot::kin
