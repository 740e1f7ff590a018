#pragma once
// Macro calls that parameters make (docs/dialect.md): a G code of No.
// 6050-6059 calls O9010-O9019, an M code of No. 6080-6089 calls
// O9020-O9029, each like G65 with the block's other words as arguments.
// `pivot check` reads the same parameters as `pivot run --params` and judges
// such a block as run does (tools/src/check.cpp); the controller's own
// lookup is in controller_impl.hpp / m_code_calls.cpp.

#include <array>
#include <string>

#include "pivot/interp/block.hpp"

namespace pivot::interp {

struct MacroCallCodes {
  std::array<double, 10> g{};  // No. 6050-6059 (0 = none)
  std::array<double, 10> m{};  // No. 6080-6089 (0 = none)
  /// The program the code calls, or -1.
  long g_program(double code) const;
  long m_program(double code) const;
  /// No code calls a macro (every entry 0): no block is a macro call.
  bool none() const {
    for (size_t k = 0; k < g.size(); ++k)
      if (g[k] > 0 || m[k] > 0) return false;
    return true;
  }
};

/// A block whose literal G word (or, without G65 / a G call, M word) is a
/// parameter-made call: true, with `program` the called O number and
/// `column` the calling word; `problem` is set (alarm PS0129 at
/// `problem_column`) when another G code shares the block.
struct MacroCallBlock {
  long program = -1;
  int column = 0;
  std::string problem;
  int problem_column = 0;
};
bool macro_call_block(const Block& b, const MacroCallCodes& codes, MacroCallBlock& out);

}  // namespace pivot::interp
