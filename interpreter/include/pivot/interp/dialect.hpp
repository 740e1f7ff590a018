#pragma once
// The everyday Fanuc milling dialect beyond the motion codes (docs/dialect.md):
// the M codes a machine knows, the date/time source of #3011/#3012, and the
// text-visible checks that `pivot check` and `pivot run` share.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pivot/diag/diagnostic.hpp"
#include "pivot/interp/block.hpp"

namespace pivot::interp {

/// What an M code outside the machine's list does (machine key
/// `m_codes: unknown:`).
enum class UnknownMCode : uint8_t { Alarm, Warning };

/// The M codes a machine knows (machine key `m_codes:`). Without a list
/// (`configured` false) every M code is accepted, as before. M00 M01 M02
/// M30 M98 M99 are always known. `subprogram_calls[k]` is the M code of
/// parameter No. 6071+k: it calls O(9001+k) like M98 (k < 9).
struct MCodeTable {
  bool configured = false;
  std::vector<int> known;
  std::vector<int> subprogram_calls;
  UnknownMCode unknown = UnknownMCode::Alarm;

  /// The program an M code calls (No. 6071-6079 -> O9001-O9009), or -1.
  long subprogram(int m) const {
    for (size_t k = 0; k < subprogram_calls.size(); ++k)
      if (subprogram_calls[k] == m) return 9001 + static_cast<long>(k);
    return -1;
  }
  bool knows(int m) const {
    if (!configured || m == 0 || m == 1 || m == 2 || m == 30 || m == 98 || m == 99) return true;
    for (int k : known)
      if (k == m) return true;
    return subprogram(m) >= 0;
  }
};

/// Date and time for #3011 (YYYYMMDD) and #3012 (HHMMSS). The interpreter
/// never reads a clock: tools/ injects one (or a fixed value for goldens,
/// `pivot run --date`). Without it both read 0.
struct DateTime {
  long yyyymmdd = 0;
  long hhmmss = 0;
};
using DateTimeSource = std::function<DateTime()>;

/// Text-visible checks of one parsed block that `pivot run` makes before any
/// motion, with the same alarm code and message: G codes the control does not
/// have or pivot does not simulate, M codes (decimal point, sign, the
/// machine's list), G04 P with a decimal point. Only literal words are judged
/// (an expression needs the run). Appends one diagnostic at most (the first
/// problem, as run stops there) and returns false when it did.
bool check_block_text(const Block& b, const std::string& file, const MCodeTable& m_codes, const std::string& machine,
                      std::vector<Diagnostic>& out);

/// The message of a G code the control lacks or pivot does not simulate
/// (`code` gets the alarm), or empty when the code is known and simulated.
std::string g_code_problem(double value, const char*& code);

/// G05.1's Q (Q1 look-ahead on, Q0 off): the message of a missing Q, a Q
/// with a decimal point or one other than 0 / 1 (`code` gets the alarm), or
/// empty. Run and check share it.
std::string g05_1_q_problem(bool present, double value, bool decimal_point, const char*& code);

/// The message of an M code outside the machine's list ("M61 is not an M code
/// of machine M (machine file m_codes)"), or empty.
std::string m_code_problem(int m, const MCodeTable& m_codes, const std::string& machine);

}  // namespace pivot::interp
