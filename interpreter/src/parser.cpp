// Lexer and parser for one Fanuc block. Hand-written: the streaming hot path
// parses plain words without touching the expression arena, and nothing here
// allocates once the Block's buffers have grown.

#include <array>
#include <bit>
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "pivot/interp/alarms.hpp"
#include "pivot/interp/block.hpp"

namespace pivot::interp {
namespace {

constexpr int kMaxBracketDepth = 5;  // Fanuc: 5 levels incl. function brackets
constexpr int kMaxDigits = 15;       // significant digits in one literal
constexpr size_t kMaxNodes = 512;    // expression nodes per block (bounds evaluation depth)
constexpr int kMaxNesting = 64;      // unary signs / '#' indirections in a row

constexpr char up(char c) { return (c >= 'a' && c <= 'z') ? static_cast<char>(c - 32) : c; }
constexpr bool is_digit(char c) { return c >= '0' && c <= '9'; }
constexpr bool is_alpha(char c) { return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'); }

// Character classes of the plain-word hot path (plain_words()), one table look-up each.
enum : uint8_t {
  kBlank = 1,        // ' ' '\t'
  kLetter = 2,       // A-Z a-z
  kWordLetter = 4,   // a letter other than O and N (those start a program or sequence number)
  kLiteralHead = 8,  // a digit or '.'
  kSign = 16         // '+' '-'
};
constexpr std::array<uint8_t, 256> kClass = [] {
  std::array<uint8_t, 256> t{};
  for (int c = 0; c < 256; ++c) {
    const char ch = static_cast<char>(c);
    if (ch == ' ' || ch == '\t') t[c] |= kBlank;
    if (is_alpha(ch)) t[c] |= up(ch) == 'O' || up(ch) == 'N' ? kLetter : kLetter | kWordLetter;
    if (is_digit(ch) || ch == '.') t[c] |= kLiteralHead;
    if (ch == '+' || ch == '-') t[c] |= kSign;
  }
  return t;
}();
inline uint8_t char_class(char c) { return kClass[static_cast<unsigned char>(c)]; }

class Lexer {
 public:
  Lexer(std::string_view text, int line, const std::string& file, Block& out, std::vector<Diagnostic>& diags)
      : s_(text), line_(line), file_(file), b_(out), diags_(diags) {}

  bool run();

 private:
  // --- low-level scanning -------------------------------------------------
  bool at_end() const { return i_ >= s_.size(); }
  char peek(size_t k = 0) const { return i_ + k < s_.size() ? s_[i_ + k] : '\0'; }
  int col() const { return static_cast<int>(i_) + 1; }
  // Inline fast path: blanks are stepped over here; only a comment calls out.
  [[gnu::always_inline]] void skip_blanks() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t')) ++i_;
    if (i_ < s_.size() && s_[i_] == '(') skip_blanks_slow();
  }
  [[gnu::noinline]] void skip_blanks_slow() {
    while (i_ < s_.size()) {
      char c = s_[i_];
      if (c == ' ' || c == '\t') {
        ++i_;
      } else if (c == '(') {
        if (!comment()) return;
      } else {
        break;
      }
    }
  }
  // Does the text at the cursor start with keyword `kw` (case-insensitive)?
  bool keyword(const char* kw) const {
    if (i_ >= s_.size() || up(s_[i_]) != kw[0]) return false;  // most tests end here, before strlen
    size_t n = std::strlen(kw);
    if (i_ + n > s_.size()) return false;
    for (size_t k = 0; k < n; ++k)
      if (up(s_[i_ + k]) != kw[k]) return false;
    return true;
  }
  /// The length of `full` or of its two-letter abbreviation `abbr` (the
  /// Macro B short forms, docs/dialect.md) at the cursor, or 0.
  size_t keyword_or(const char* full, const char* abbr) const {
    return keyword(full) ? std::strlen(full) : keyword(abbr) ? 2 : 0;
  }
  // Out of line and cold: the message strings are built only on the way to an alarm.
  [[gnu::cold, gnu::noinline]] bool error(int column, const char* code, std::string msg) {
    if (!failed_)
      diags_.push_back(Diagnostic{SourceLocation{file_, line_, column}, std::move(msg), code, Severity::Error});
    failed_ = true;
    return false;
  }
  bool comment();

  // --- pieces --------------------------------------------------------------
  bool number(double& value, bool& has_decimal, bool allow_sign);
  [[gnu::cold, gnu::noinline]] bool number_error(size_t start, size_t stop, int digits);
  bool integer(long& value, int max_digits);
  /// The address at the cursor (O, N, ':') and its number of up to 8 digits.
  bool address_number(long& out) {
    ++i_;
    skip_blanks();
    long v = 0;
    if (!integer(v, 8)) return false;
    out = v;
    return true;
  }
  bool word(char letter, int column);
  bool plain_words();
  bool statement();
  bool dprnt();
  bool assignment(int32_t& lhs, int32_t& rhs);
  bool bracket_condition(int32_t& out);

  // --- expressions (Macro B) ----------------------------------------------
  int32_t node(Op op, int column, int32_t a = -1, int32_t b = -1, double number = 0.0) {
    if (b_.nodes.size() >= kMaxNodes) {
      error(column, alarm::kIllegalExpression,
            "expression too long (more than " + std::to_string(kMaxNodes) + " operands and operators in one block)");
      return 0;
    }
    b_.nodes.push_back(ExprNode{op, number, a, b, static_cast<int32_t>(column)});
    return static_cast<int32_t>(b_.nodes.size() - 1);
  }
  // Guards the recursive descent: unary signs and '#' indirections nest
  // without brackets, so they are counted here.
  bool enter(int column) {
    if (++nest_ > kMaxNesting) return error(column, alarm::kTooManyBrackets, "expression nested too deeply");
    return true;
  }
  bool expr(int32_t& out);  // comparison level
  bool sum(int32_t& out);   // + - OR XOR
  bool term(int32_t& out);  // * / AND MOD
  /// A binary operator of one precedence level: a symbol, or (symbol 0) a
  /// Macro B word with its two-letter abbreviation (null: none).
  struct BinaryOp {
    char symbol;
    const char* word;
    const char* abbrev;
    Op op;
  };
  template <size_t N>
  bool left_assoc(int32_t& out, bool (Lexer::*operand)(int32_t&), const BinaryOp (&ops)[N]);
  size_t binary_op(const BinaryOp* ops, size_t n, Op& op) const;  // its length at the cursor, or 0
  bool unary(int32_t& out);
  bool primary(int32_t& out);
  bool variable(int32_t& out);  // at '#'
  bool bracket(int32_t& out);   // at '['
  bool function(Op op, size_t name_len, int32_t& out);

  std::string_view s_;
  size_t i_ = 0;
  int line_;
  const std::string& file_;
  Block& b_;
  std::vector<Diagnostic>& diags_;
  int depth_ = 0;
  int nest_ = 0;
  bool failed_ = false;
};

bool Lexer::comment() {
  // at '('
  int start = col();
  size_t close = s_.find(')', i_ + 1);
  if (close == std::string_view::npos)
    return error(start, alarm::kUnclosedComment, "comment '(' is not closed by ')' on this line");
  const std::string_view text = s_.substr(i_ + 1, close - i_ - 1);
  if (b_.first_comment.empty() && !text.empty()) b_.first_comment.assign(text);
  // "(TAG NAME)": labels the motions from this block on (pivot diff --align tag)
  if (b_.tag.empty() && text.size() > 4 && text.substr(0, 4) == "TAG ") {
    const size_t first = text.find_first_not_of(' ', 4), last = text.find_last_not_of(' ');
    if (first != std::string_view::npos) b_.tag.assign(text.substr(first, last - first + 1));
  }
  i_ = close + 1;
  return true;
}

bool Lexer::integer(long& value, int max_digits) {
  int start = col();
  long v = 0;
  int digits = 0;
  while (!at_end() && is_digit(peek())) {
    v = v * 10 + (peek() - '0');
    ++digits;
    ++i_;
    if (digits > max_digits)
      return error(start, alarm::kTooManyDigits, "too many digits (at most " + std::to_string(max_digits) + ")");
  }
  if (digits == 0) return error(start, alarm::kNoDataAfterAddress, "expected a number");
  value = v;
  return true;
}

// A decimal literal: sign (if allowed), digits, '.', digits. `value` is
// set only for 1 to 15 digits (the others are alarms).
struct Literal {
  double value = 0.0;
  int digits = 0;
  bool has_decimal = false;
};

// Decimal digits from `p` on, accumulated into `mant`; the end of the run.
// Past 19 digits the mantissa wraps, but more than 15 digits is an alarm anyway.
[[gnu::always_inline]] inline const char* digit_run(const char* p, const char* end, uint64_t& mant) {
  for (unsigned d; p < end && (d = static_cast<unsigned>(static_cast<unsigned char>(*p)) - '0') <= 9; ++p)
    mant = mant * 10 + d;
  return p;
}

// Eight bytes at a time (SWAR), little-endian: byte k of a word is the
// character at p + k.
constexpr uint64_t kBytes(uint8_t b) { return 0x0101010101010101ULL * b; }

// Bit 7 of every byte of `x` that is not an ASCII digit.
inline uint64_t non_digits(uint64_t x) {
  const uint64_t lo = x & kBytes(0x7F);  // no byte carries into the next below
  return (~(lo + kBytes(0x80 - '0')) | (lo + kBytes(0x80 - '9' - 1)) | x) & kBytes(0x80);
}

// The value of the first n (0..8) bytes of `x`, which are digits.
inline uint64_t digits_value(uint64_t x, int n) {
  uint64_t d = x - kBytes('0');  // exact in bytes 0..n-1 (no borrow reaches them)
  const int shift = 4 * (8 - n);
  d = (d << shift) << shift;  // the digits to the top, zeros (leading) below; n = 0: 0
  d = (d * 10 + (d >> 8)) & 0x00FF00FF00FF00FFULL;
  d = (d * 100 + (d >> 16)) & 0x0000FFFF0000FFFFULL;
  return (d * 10000 + (d >> 32)) & 0xFFFFFFFFULL;
}

// The fast path of scan_literal(), when the text from `begin` has at least
// 8 bytes: the digits, '.' and digits among the 8 bytes at `p` (the bytes
// past `end` read as 0) into `mant`, `int_digits`, `frac` and `dot`; `stop`
// past them. `complete`: the literal ends there; else all 8 bytes were part
// of it (or, with fewer than 8 bytes of text, none was read and every output
// is left as it was) and the caller reads on byte by byte.
inline void literal8(const char* p, const char* begin, const char* end, uint64_t& mant, int& int_digits, int& frac,
                     bool& dot, const char*& stop, bool& complete) {
  if constexpr (std::endian::native != std::endian::little) return;
  uint64_t x;
  const std::ptrdiff_t avail = end - p;
  if (avail >= 8) {
    std::memcpy(&x, p, 8);
  } else {
    if (avail <= 0 || end - begin < 8) return;
    std::memcpy(&x, end - 8, 8);  // the text's last 8 bytes: shift p's to the bottom
    x >>= 8 * (8 - avail);
  }
  const uint64_t nd = non_digits(x);
  const int n1 = std::countr_zero(nd) >> 3;  // integer digits
  if (n1 == 8) {
    mant = digits_value(x, 8);
    int_digits = 8;
    stop = p + 8;
    complete = false;
    return;
  }
  dot = ((x >> (8 * n1)) & 0xFF) == '.';
  if (!dot) {
    int_digits = n1;
    mant = digits_value(x, n1);
    stop = p + n1;
    complete = true;
    return;
  }
  const int n2 = std::countr_zero(nd & (nd - 1)) >> 3;        // the first non-digit after the '.'
  const uint64_t below = (1ULL << (8 * n1)) - 1;              // n1 <= 7
  const uint64_t joined = (x & below) | ((x >> 8) & ~below);  // the '.' taken out
  int_digits = n1;
  frac = n2 - 1 - n1;
  mant = digits_value(joined, n2 - 1);
  stop = p + n2;
  complete = n2 < 8;
}

// One pass over the literal at `p` (text from `begin`): scan and
// accumulate the mantissa together (integer digits, then the fraction's);
// the end of the literal.
[[gnu::always_inline]] inline const char* scan_literal(const char* p, const char* begin, const char* end,
                                                       bool allow_sign, Literal& lit) {
  bool neg = false;
  if (allow_sign && p < end && (*p == '+' || *p == '-')) neg = *p++ == '-';
  uint64_t mant = 0;
  int int_digits = 0, frac = 0;
  bool dot = false, complete = false;
  literal8(p, begin, end, mant, int_digits, frac, dot, p, complete);
  if (!complete) {  // on byte by byte, after the 8 bytes read or from the start
    if (!dot) {
      const char* const int_start = p;
      p = digit_run(p, end, mant);
      int_digits += static_cast<int>(p - int_start);
      dot = p < end && *p == '.';
      p += dot;
    }
    if (dot) {
      const char* const frac_start = p;
      p = digit_run(p, end, mant);
      frac += static_cast<int>(p - frac_start);
    }
  }
  const int digits = int_digits + frac;
  lit.digits = digits;
  lit.has_decimal = dot;
  if (digits > 0 && digits <= kMaxDigits) [[likely]] {
    // At most 15 digits: the mantissa is exact in a double and one division
    // by an exact power of ten is correctly rounded, so this equals strtod
    // (and std::from_chars), at a fraction of their cost.
    static constexpr double kPow10[] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                        1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
    const double v = static_cast<double>(mant) / kPow10[frac];
    lit.value = neg ? -v : v;
  }
  return p;
}

bool Lexer::number(double& value, bool& has_decimal, bool allow_sign) {
  skip_blanks();
  const char* const base = s_.data();
  Literal lit;
  const size_t stop = static_cast<size_t>(scan_literal(base + i_, base, base + s_.size(), allow_sign, lit) - base);
  has_decimal = lit.has_decimal;
  if (lit.digits == 0 || lit.digits > kMaxDigits) return number_error(i_, stop, lit.digits);
  i_ = stop;
  value = lit.value;
  return true;
}

bool Lexer::number_error(size_t start, size_t stop, int digits) {
  const int start_col = static_cast<int>(start) + 1;
  if (digits == 0) {
    i_ = start;
    return error(start_col, alarm::kNoDataAfterAddress, "expected a number");
  }
  i_ = stop;
  return error(start_col, alarm::kTooManyDigits, "too many digits (at most " + std::to_string(kMaxDigits) + ")");
}

bool Lexer::variable(int32_t& out) {
  int c = col();
  if (!enter(c)) return false;
  ++i_;  // '#'
  skip_blanks();
  int32_t index = -1;
  if (peek() == '[') {
    if (!bracket(index)) return false;
  } else if (is_digit(peek())) {
    long n = 0;
    int nc = col();
    if (!integer(n, 6)) return false;
    index = node(Op::Number, nc, -1, -1, static_cast<double>(n));
  } else if (peek() == '#') {
    if (!variable(index)) return false;  // ##1 indirect (accepted as #[#1])
  } else {
    return error(c, alarm::kIllegalExpression, "'#' must be followed by a number or [expression]");
  }
  out = node(Op::Var, c, index);
  --nest_;
  return !failed_;
}

bool Lexer::bracket(int32_t& out) {
  int c = col();
  if (++depth_ > kMaxBracketDepth) return error(c, alarm::kTooManyBrackets, "brackets nested deeper than 5 levels");
  ++i_;  // '['
  if (!expr(out)) return false;
  skip_blanks();
  if (peek() != ']') return error(col(), alarm::kIllegalExpression, "expected ']'");
  ++i_;
  --depth_;
  return true;
}

bool Lexer::function(Op op, size_t name_len, int32_t& out) {
  int c = col();
  i_ += name_len;
  skip_blanks();
  if (peek() != '[') return error(col(), alarm::kIllegalExpression, "function needs its argument in [ ]");
  if (op == Op::Pow || op == Op::Atan) {
    // POW[a,b]; ATAN[a,b] (30i) or ATAN[a]/[b] (classic).
    if (++depth_ > kMaxBracketDepth)
      return error(col(), alarm::kTooManyBrackets, "brackets nested deeper than 5 levels");
    ++i_;
    int32_t a = -1;
    if (!expr(a)) return false;
    skip_blanks();
    if (peek() == ',') {
      ++i_;
      int32_t bb = -1;
      if (!expr(bb)) return false;
      skip_blanks();
      if (peek() != ']') return error(col(), alarm::kIllegalExpression, "expected ']'");
      ++i_;
      --depth_;
      out = node(op == Op::Pow ? Op::Pow : Op::Atan2, c, a, bb);
      return true;
    }
    if (peek() != ']') return error(col(), alarm::kIllegalExpression, "expected ']'");
    ++i_;
    --depth_;
    if (op == Op::Pow) return error(c, alarm::kIllegalExpression, "POW needs two arguments: POW[a,b]");
    size_t save = i_;
    skip_blanks();
    if (peek() == '/') {
      size_t slash = i_;
      ++i_;
      skip_blanks();
      if (peek() == '[') {
        int32_t bb = -1;
        if (!bracket(bb)) return false;
        out = node(Op::Atan2, c, a, bb);
        return true;
      }
      i_ = slash;  // an ordinary division follows
    } else {
      i_ = save;
    }
    out = node(Op::Atan, c, a);
    return true;
  }
  int32_t a = -1;
  if (!bracket(a)) return false;
  out = node(op, c, a);
  return true;
}

bool Lexer::primary(int32_t& out) {
  skip_blanks();
  if (failed_) return false;
  char ch = peek();
  if (ch == '#') return variable(out);
  if (ch == '[') return bracket(out);
  if (is_digit(ch) || ch == '.') {
    int c = col();
    double v = 0;
    bool dec = false;
    if (!number(v, dec, false)) return false;
    out = node(Op::Number, c, -1, -1, v);
    return true;
  }
  struct Fn {
    const char* name;
    Op op;
  };
  static constexpr Fn kFns[] = {{"ASIN", Op::Asin},
                                {"ACOS", Op::Acos},
                                {"ATAN", Op::Atan},
                                {"SIN", Op::Sin},
                                {"COS", Op::Cos},
                                {"TAN", Op::Tan},
                                {"SQRT", Op::Sqrt},
                                {"SQR", Op::Sqrt},
                                {"ABS", Op::Abs},
                                {"ROUND", Op::Round},
                                {"RND", Op::Round},
                                {"FIX", Op::Fix},
                                {"FUP", Op::Fup},
                                {"LN", Op::Ln},
                                {"EXP", Op::Exp},
                                {"POW", Op::Pow},
                                {"BIN", Op::Bin},
                                {"BCD", Op::Bcd},
                                // the two-letter abbreviations, after every full name [U]
                                {"AS", Op::Asin},
                                {"AC", Op::Acos},
                                {"AT", Op::Atan},
                                {"SI", Op::Sin},
                                {"CO", Op::Cos},
                                {"TA", Op::Tan},
                                {"SQ", Op::Sqrt},
                                {"AB", Op::Abs},
                                {"RO", Op::Round},
                                {"FI", Op::Fix},
                                {"FU", Op::Fup},
                                {"EX", Op::Exp},
                                {"PO", Op::Pow},
                                {"BI", Op::Bin},
                                {"BC", Op::Bcd}};
  for (const Fn& f : kFns)
    if (keyword(f.name)) return function(f.op, std::strlen(f.name), out);
  if (at_end()) return error(col(), alarm::kIllegalExpression, "expression ends too early");
  return error(col(), alarm::kIllegalExpression, std::string("unexpected '") + ch + "' in expression");
}

bool Lexer::unary(int32_t& out) {
  skip_blanks();
  if (peek() == '-' || peek() == '+') {
    bool neg = peek() == '-';
    int c = col();
    if (!enter(c)) return false;
    ++i_;
    int32_t a = -1;
    if (!unary(a)) return false;
    out = neg ? node(Op::Neg, c, a) : a;
    --nest_;
    return !failed_;
  }
  return primary(out);
}

// One level of left-associative binary operators: operand (op operand)*.
template <size_t N>
bool Lexer::left_assoc(int32_t& out, bool (Lexer::*operand)(int32_t&), const BinaryOp (&ops)[N]) {
  if (!(this->*operand)(out)) return false;
  for (;;) {
    skip_blanks();
    Op op;
    const size_t len = binary_op(ops, N, op);
    if (len == 0) return true;
    const int c = col();
    i_ += len;
    int32_t rhs = -1;
    if (!(this->*operand)(rhs)) return false;
    out = node(op, c, out, rhs);
  }
}

size_t Lexer::binary_op(const BinaryOp* ops, size_t n, Op& op) const {
  for (size_t k = 0; k < n; ++k) {
    const BinaryOp& o = ops[k];
    const size_t len = o.symbol   ? (peek() == o.symbol ? 1 : 0)
                       : o.abbrev ? keyword_or(o.word, o.abbrev)
                                  : (keyword(o.word) ? std::strlen(o.word) : 0);
    if (len > 0) {
      op = o.op;
      return len;
    }
  }
  return 0;
}

bool Lexer::term(int32_t& out) {
  static constexpr BinaryOp kOps[] = {{'*', nullptr, nullptr, Op::Mul},
                                      {'/', nullptr, nullptr, Op::Div},
                                      {0, "AND", "AN", Op::And},
                                      {0, "MOD", "MO", Op::Mod}};
  return left_assoc(out, &Lexer::unary, kOps);
}

bool Lexer::sum(int32_t& out) {
  static constexpr BinaryOp kOps[] = {{'+', nullptr, nullptr, Op::Add},
                                      {'-', nullptr, nullptr, Op::Sub},
                                      {0, "OR", nullptr, Op::Or},
                                      {0, "XOR", "XO", Op::Xor}};
  return left_assoc(out, &Lexer::term, kOps);
}

bool Lexer::expr(int32_t& out) {
  if (!sum(out)) return false;
  skip_blanks();
  struct Cmp {
    const char* name;
    Op op;
  };
  static constexpr Cmp kCmps[] = {{"EQ", Op::Eq}, {"NE", Op::Ne}, {"GT", Op::Gt},
                                  {"GE", Op::Ge}, {"LT", Op::Lt}, {"LE", Op::Le}};
  for (const Cmp& k : kCmps) {
    if (keyword(k.name)) {
      int c = col();
      i_ += 2;
      int32_t rhs = -1;
      if (!sum(rhs)) return false;
      out = node(k.op, c, out, rhs);
      return true;
    }
  }
  return true;
}

bool Lexer::bracket_condition(int32_t& out) {
  skip_blanks();
  if (peek() != '[') return error(col(), alarm::kMacroFormat, "condition must be in [ ], e.g. IF [#1 GT 0]");
  return bracket(out);
}

bool Lexer::assignment(int32_t& lhs, int32_t& rhs) {
  skip_blanks();
  int c = col();
  if (peek() != '#') return error(c, alarm::kMacroFormat, "expected '#' variable");
  int32_t var = -1;
  if (!variable(var)) return false;
  lhs = b_.nodes[static_cast<size_t>(var)].a;  // the variable-number expression
  skip_blanks();
  if (peek() != '=') return error(col(), alarm::kMacroFormat, "expected '=' after the variable");
  ++i_;
  skip_blanks();
  if (at_end()) return error(col(), alarm::kIllegalExpression, "nothing after '='");
  return expr(rhs);
}

bool Lexer::statement() {
  int c = col();
  b_.statement_column = c;
  if (keyword("IF")) {
    i_ += 2;
    if (!bracket_condition(b_.cond)) return false;
    skip_blanks();
    if (const size_t n = keyword_or("GOTO", "GO")) {
      i_ += n;
      b_.kind = StatementKind::IfGoto;
      skip_blanks();
      if (at_end()) return error(col(), alarm::kMacroFormat, "GOTO needs a sequence number");
      return expr(b_.target);
    }
    if (const size_t n = keyword_or("THEN", "TH")) {
      i_ += n;
      b_.kind = StatementKind::IfThen;
      return assignment(b_.lhs, b_.rhs);
    }
    return error(col(), alarm::kMacroFormat, "IF [..] must be followed by GOTO or THEN");
  }
  if (keyword("POPEN")) {
    i_ += 5;
    b_.kind = StatementKind::Popen;
    return true;
  }
  if (keyword("PCLOS")) {
    i_ += 5;
    b_.kind = StatementKind::Pclos;
    return true;
  }
  if (keyword("DPRNT")) {
    i_ += 5;
    b_.kind = StatementKind::Dprnt;
    return dprnt();
  }
  if (const size_t n = keyword_or("WHILE", "WH")) {
    i_ += n;
    if (!bracket_condition(b_.cond)) return false;
    skip_blanks();
    if (!keyword("DO")) return error(col(), alarm::kMacroFormat, "WHILE [..] must be followed by DOm");
    i_ += 2;
    b_.kind = StatementKind::While;
  } else if (const size_t g = keyword_or("GOTO", "GO")) {
    i_ += g;
    b_.kind = StatementKind::Goto;
    skip_blanks();
    if (at_end()) return error(col(), alarm::kMacroFormat, "GOTO needs a sequence number");
    return expr(b_.target);
  } else if (const size_t e = keyword_or("END", "EN")) {
    i_ += e;
    b_.kind = StatementKind::End;
  } else if (keyword("DO")) {
    i_ += 2;
    b_.kind = StatementKind::While;  // bare DOm: endless loop
  } else {
    return error(c, alarm::kImproperAddress, std::string("unknown word '") + up(peek()) + up(peek(1)) + "...'");
  }
  skip_blanks();
  int mc = col();
  long m = 0;
  if (!is_digit(peek())) return error(mc, alarm::kIllegalLoopNumber, "loop number m (1-3) missing");
  if (!integer(m, 3)) return false;
  if (m < 1 || m > 3)
    return error(mc, alarm::kIllegalLoopNumber, "loop number " + std::to_string(m) + " is not 1, 2 or 3");
  b_.loop_id = static_cast<int>(m);
  return true;
}

// DPRNT[ ... ]: blanks are ignored and '*' prints a blank (Fanuc); text is
// letters, digits and + - . , / : = ? ; a variable is #n or #[expr],
// followed by [ab]: a integer digits (1-9), b decimal digits (0-9).
bool Lexer::dprnt() {
  skip_blanks();
  if (peek() != '[') return error(col(), alarm::kMacroFormat, "DPRNT must be followed by [ ... ]");
  ++i_;
  auto flush_text = [&](uint32_t begin) {
    if (b_.print_text.size() > begin)
      b_.print_items.push_back(
          PrintItem{false, -1, 0, 0, begin, static_cast<uint32_t>(b_.print_text.size() - begin), 0});
  };
  uint32_t text_begin = 0;
  for (;;) {
    while (peek() == ' ' || peek() == '\t') ++i_;
    if (at_end()) return error(col(), alarm::kTooManyBrackets, "DPRNT[ is not closed with ]");
    char ch = peek();
    if (ch == ']') {
      flush_text(text_begin);
      ++i_;
      return true;
    }
    if (ch == '#') {
      flush_text(text_begin);
      int c = col();
      int32_t var = -1;
      if (!variable(var)) return false;
      while (peek() == ' ' || peek() == '\t') ++i_;
      if (peek() != '[')
        return error(col(), alarm::kMacroFormat,
                     "DPRNT variable needs its digits, e.g. #100[53] (3 integer, 3 decimal)");
      ++i_;
      int dc = col();
      if (!is_digit(peek()) || !is_digit(peek(1)) || peek(2) != ']' || peek() == '0')
        return error(dc, alarm::kMacroFormat,
                     "DPRNT digits must be two digits [ab]: a = 1-9 integer, b = 0-9 decimal digits");
      PrintItem it;
      it.is_var = true;
      it.expr = var;
      it.int_digits = static_cast<uint8_t>(peek() - '0');
      it.dec_digits = static_cast<uint8_t>(peek(1) - '0');
      it.column = c;
      i_ += 3;
      b_.print_items.push_back(it);
      text_begin = static_cast<uint32_t>(b_.print_text.size());
      continue;
    }
    if (is_alpha(ch) || is_digit(ch) || std::strchr("+-.,/:=?*", ch)) {
      if (b_.print_text.size() > 4096) return error(col(), alarm::kMacroFormat, "DPRNT text too long");
      b_.print_text += ch == '*' ? ' ' : ch;
      ++i_;
      continue;
    }
    return error(col(), alarm::kMacroFormat, std::string("character '") + ch + "' cannot be printed by DPRNT");
  }
}

bool Lexer::word(char letter, int column) {
  Word w;
  w.letter = letter;
  w.column = static_cast<int32_t>(column);
  ++i_;  // the letter
  skip_blanks();
  if (failed_) return false;
  char ch = peek();
  bool neg = false;
  size_t sign_pos = i_;
  if (ch == '+' || ch == '-') {
    neg = ch == '-';
    ++i_;
    skip_blanks();
    ch = peek();
  }
  if (ch == '#' || ch == '[') {
    int32_t e = -1;
    if (ch == '#' ? !variable(e) : !bracket(e)) return false;
    w.expr = neg ? node(Op::Neg, column, e) : e;
  } else if (is_digit(ch) || ch == '.') {
    i_ = sign_pos;
    if (!number(w.literal, w.has_decimal, true)) return false;
  } else {
    if (at_end() || ch == ';' || ch == ' ')
      return error(column, alarm::kNoDataAfterAddress, std::string("address ") + letter + " has no value");
    return error(column, alarm::kNoDataAfterAddress,
                 std::string("address ") + letter + " must be followed by a number, # or [");
  }
  w.end_column = static_cast<int32_t>(col());
  b_.words.push_back(w);
  return true;
}

// The hot path, nearly every word of a CAM program: blanks, then an address
// letter (not O or N, not the start of a two-letter word) with a literal
// right after it, read on local pointers. Stops at anything else
// with the cursor there; run() reads that the general way (word() would
// read these words the same).
bool Lexer::plain_words() {
  const char* const base = s_.data();
  const char* const end = base + s_.size();
  const char* p = base + i_;
  Word w;
  for (;;) {
    while (p < end && (char_class(*p) & kBlank)) ++p;
    if (end - p < 2) break;
    const uint8_t letter = char_class(p[0]), next = char_class(p[1]);
    if (!(letter & kWordLetter) || (next & kLetter)) break;
    if (!(next & kLiteralHead) && !((next & kSign) && end - p > 2 && (char_class(p[2]) & kLiteralHead))) break;
    const char u = up(*p);
    Literal lit;
    const char* const q = scan_literal(p + 1, base, end, true, lit);
    if (lit.digits == 0 || lit.digits > kMaxDigits)
      return number_error(static_cast<size_t>(p + 1 - base), static_cast<size_t>(q - base), lit.digits);
    w.letter = u;
    w.has_decimal = lit.has_decimal;
    w.literal = lit.value;
    w.column = static_cast<int32_t>(p - base) + 1;
    w.end_column = static_cast<int32_t>(q - base) + 1;
    b_.words.push_back(w);
    p = q;
  }
  i_ = static_cast<size_t>(p - base);
  return true;
}

bool Lexer::run() {
  b_.line = line_;
  skip_blanks();
  if (failed_) return false;
  if (peek() == '%') {
    b_.tape_mark = true;
    return true;
  }
  if (peek() == '/') {
    b_.skip_column = col();
    ++i_;
    b_.skip_level = 1;
    if (is_digit(peek()) && peek() != '0') {
      b_.skip_level = peek() - '0';
      ++i_;
    }
  }
  bool statement_done = false;
  for (;;) {
    if (!statement_done && !plain_words()) return false;
    skip_blanks();
    if (failed_) return false;
    if (at_end()) break;
    char ch = peek();
    int c = col();
    if (ch == ';') break;  // end of block; the rest of the line is ignored
    if (statement_done) {
      if (is_alpha(ch)) return error(c, alarm::kMacroAndNcWords, "a macro statement and NC words cannot share a block");
      return error(c, alarm::kMacroFormat, "unexpected text after the macro statement");
    }
    char u = up(ch);
    // ISO program number ":1234" (the same as O1234; ':' is the ISO code's
    // program-number character, FANUC.md "Program format").
    if (ch == ':' && b_.words.empty() && b_.n_number < 0 && b_.program_number < 0) u = 'O';
    if (ch == '#') {
      if (!b_.words.empty())
        return error(c, alarm::kMacroAndNcWords, "a macro statement and NC words cannot share a block");
      b_.kind = StatementKind::Assign;
      b_.statement_column = c;
      if (!assignment(b_.lhs, b_.rhs)) return false;
      statement_done = true;
      continue;
    }
    if (u == 'O' && !is_alpha(ch)) {  // ':' program number
      if (!address_number(b_.program_number)) return false;
      continue;
    }
    if (is_alpha(ch)) {
      char next = up(peek(1));
      if (is_alpha(next)) {
        if (!b_.words.empty())
          return error(c, alarm::kMacroAndNcWords, "a macro statement and NC words cannot share a block");
        if (!statement()) return false;
        statement_done = true;
        continue;
      }
      if (u == 'O' && b_.words.empty() && b_.n_number < 0 && b_.program_number < 0) {
        if (!address_number(b_.program_number)) return false;
        continue;
      }
      if (u == 'N' && b_.words.empty() && b_.n_number < 0) {
        b_.n_column = c;
        if (!address_number(b_.n_number)) return false;
        continue;
      }
      if (!word(u, c)) return false;
      continue;
    }
    if (is_digit(ch) || ch == '-' || ch == '+' || ch == '.')
      return error(c, alarm::kAddressNotFound, "number without an address letter");
    return error(c, alarm::kImproperAddress, std::string("character '") + ch + "' is not allowed here");
  }
  b_.empty = b_.words.empty() && b_.kind == StatementKind::Nc && b_.program_number < 0;
  return true;
}

}  // namespace

bool parse_block(std::string_view text, int line, const std::string& file, Block& out,
                 std::vector<Diagnostic>& diagnostics) {
  out.clear();
  if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
  Lexer lx(text, line, file, out, diagnostics);
  return lx.run();
}

ParseResult parse(std::string_view text, const std::string& file) {
  ParseResult r;
  int line = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t nl = text.find_first_of("\r\n", pos);  // LF, CR or CR LF ends a block (LineReader)
    std::string_view l = text.substr(pos, nl == std::string_view::npos ? text.size() - pos : nl - pos);
    ++line;
    Block b;
    if (parse_block(l, line, file, b, r.diagnostics)) r.blocks.push_back(std::move(b));
    if (nl == std::string_view::npos) break;
    pos = nl + (text[nl] == '\r' && nl + 1 < text.size() && text[nl + 1] == '\n' ? 2 : 1);
  }
  return r;
}

LineLabel scan_label(std::string_view text) {
  LineLabel lab;
  size_t i = 0;
  auto blanks = [&] {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\t')) ++i;
  };
  blanks();
  if (i < text.size() && text[i] == '%') {
    lab.tape_mark = true;
    return lab;
  }
  if (i < text.size() && text[i] == '/') {
    ++i;
    if (i < text.size() && is_digit(text[i])) ++i;
    blanks();
  }
  if (i >= text.size()) return lab;
  char u = up(text[i]);
  if (u == ':') u = 'O';  // ISO program number
  if ((u == 'N' || u == 'O') && i + 1 < text.size()) {
    size_t j = i + 1;
    while (j < text.size() && (text[j] == ' ' || text[j] == '\t')) ++j;
    if (j < text.size() && is_digit(text[j])) {
      long v = 0;
      while (j < text.size() && is_digit(text[j]) && v < 100000000) v = v * 10 + (text[j++] - '0');
      (u == 'N' ? lab.n : lab.o) = v;
    }
  }
  return lab;
}

}  // namespace pivot::interp
