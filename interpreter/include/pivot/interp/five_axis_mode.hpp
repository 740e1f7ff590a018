#pragma once
// The five-axis programming mode a ModalState holds, as one value: a
// std::variant of the four modes, each carrying its own data. A block
// transaction copies it with the rest of ModalState; the modes exclude each
// other by construction, and which mode may start while another is on is
// decided in one place (five_axis::start_conflict). The behaviour of each
// mode lives in interpreter/src/modes/<mode>.cpp (docs/interpreter.md).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <type_traits>
#include <utility>
#include <variant>

#include "pivot/kinematics/programming_mode.hpp"

namespace pivot::interp {
namespace five_axis {

/// DPP (G43 / G44 / G49): no transformation; the CAM system computes the
/// joints. Carries nothing.
struct Dpp {};

/// RTDFO, G54.2 P1..P8: the rotary table dynamic fixture offset.
struct FixtureOffset {
  int p = 1;  // fixture offset number 1..8
  /// Last programmed tool tip (machine-parallel frame whose origin rides
  /// with the table).
  Eigen::Vector3d prog_tip = Eigen::Vector3d::Zero();
};

/// RTCP, G43.4 (type 1) / G43.5 (type 2): tool centre point control.
struct Tcp {
  int code = 434;  // 434 (G43.4) / 435 (G43.5), code x 10
  /// Tip-to-pivot length: H (less the Table reference) + No. 19666.
  double length_mm = 0.0;
  /// Programming frame origin (table frame, mm).
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  /// Last programmed tool tip (programming frame).
  Eigen::Vector3d prog_tip = Eigen::Vector3d::Zero();
  /// G43.5 I J K, unit (programming frame).
  Eigen::Vector3d tool_vector = Eigen::Vector3d::UnitZ();
};

/// TW, G68.2 / G68.3 / G68.4: the tilted working plane.
struct TiltedPlane {
  int code = 682;  // 682 / 683 / 684, code x 10
  /// Feature axes in the work frame (columns X, Y, Z of the feature frame).
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  /// Feature origin in the work frame (mm).
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  /// Last programmed tool tip (feature frame).
  Eigen::Vector3d prog_tip = Eigen::Vector3d::Zero();
  /// A hybrid machine after G53.1 / G53.6: every tip of the plane is placed
  /// with the tool axis along the feature Z (the wrist's A, C solved per
  /// point: the platform's parasitic tilt changes along a move). Serial
  /// machines keep their rotaries where G53.1 put them.
  bool hold_axis = false;
};

/// The active mode. The order of the alternatives is the order of
/// kin::ProgrammingMode (checked below).
using Mode = std::variant<Dpp, FixtureOffset, Tcp, TiltedPlane>;

inline constexpr kin::ProgrammingMode kind(const Dpp&) { return kin::ProgrammingMode::Dpp; }
inline constexpr kin::ProgrammingMode kind(const FixtureOffset&) { return kin::ProgrammingMode::Rtdfo; }
inline constexpr kin::ProgrammingMode kind(const Tcp&) { return kin::ProgrammingMode::Rtcp; }
inline constexpr kin::ProgrammingMode kind(const TiltedPlane&) { return kin::ProgrammingMode::Tw; }

static_assert(
    std::is_same_v<std::variant_alternative_t<static_cast<size_t>(kin::ProgrammingMode::Dpp), Mode>, Dpp> &&
        std::is_same_v<std::variant_alternative_t<static_cast<size_t>(kin::ProgrammingMode::Rtdfo), Mode>,
                       FixtureOffset> &&
        std::is_same_v<std::variant_alternative_t<static_cast<size_t>(kin::ProgrammingMode::Rtcp), Mode>, Tcp> &&
        std::is_same_v<std::variant_alternative_t<static_cast<size_t>(kin::ProgrammingMode::Tw), Mode>, TiltedPlane>,
    "the alternatives of five_axis::Mode follow kin::ProgrammingMode");

/// The project's one mode encoding of a mode value (its variant index).
inline kin::ProgrammingMode kind(const Mode& m) { return static_cast<kin::ProgrammingMode>(m.index()); }

/// The last programmed tip of a transforming mode (its programming frame),
/// null under DPP, where the program position is the axes' own.
inline const Eigen::Vector3d* prog_tip(const Mode& m) {
  if (const auto* f = std::get_if<FixtureOffset>(&m)) return &f->prog_tip;
  if (const auto* t = std::get_if<Tcp>(&m)) return &t->prog_tip;
  if (const auto* w = std::get_if<TiltedPlane>(&m)) return &w->prog_tip;
  return nullptr;
}
inline Eigen::Vector3d* prog_tip(Mode& m) { return const_cast<Eigen::Vector3d*>(prog_tip(std::as_const(m))); }

/// Mutual exclusion, the one place: may a mode of kind `want` start while
/// `active` is on? nullptr when it may, else the alarm text (alarm
/// PS5421, alarm::kFiveAxisConflict). Starting the mode that is already on
/// (a new H, P, or G68.4 on a plane) is not a conflict; DPP always may.
const char* start_conflict(const Mode& active, kin::ProgrammingMode want);

}  // namespace five_axis
}  // namespace pivot::interp
