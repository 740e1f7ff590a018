// Parser: words and spans, the decimal-point flag, Macro B statements and
// expressions, error positions. Oracle for number parsing: strtod.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <random>
#include <string>

#include "pivot/interp/block.hpp"

using namespace pivot;
using namespace pivot::interp;

namespace {

Block parse_ok(std::string_view text) {
  Block b;
  std::vector<Diagnostic> d;
  EXPECT_TRUE(parse_block(text, 1, "t.nc", b, d)) << (d.empty() ? "" : format(d[0]));
  return b;
}

Diagnostic parse_err(std::string_view text) {
  Block b;
  std::vector<Diagnostic> d;
  EXPECT_FALSE(parse_block(text, 7, "t.nc", b, d)) << text;
  EXPECT_EQ(d.size(), 1u);
  return d.empty() ? Diagnostic{} : d[0];
}

}  // namespace

TEST(Parser, WordsLettersAndColumns) {
  Block b = parse_ok("n10 g01 x-12.5 Y+3 z.5 (comment) f1000 ;");
  EXPECT_EQ(b.n_number, 10);
  ASSERT_EQ(b.words.size(), 5u);
  EXPECT_EQ(b.words[0].letter, 'G');
  EXPECT_EQ(b.words[1].letter, 'X');
  EXPECT_DOUBLE_EQ(b.words[1].literal, -12.5);
  EXPECT_TRUE(b.words[1].has_decimal);
  EXPECT_EQ(b.words[1].column, 9);
  EXPECT_DOUBLE_EQ(b.words[2].literal, 3.0);
  EXPECT_FALSE(b.words[2].has_decimal);
  EXPECT_DOUBLE_EQ(b.words[3].literal, 0.5);
  EXPECT_TRUE(b.words[3].has_decimal);
  EXPECT_EQ(b.first_comment, "comment");
  EXPECT_FALSE(b.words[4].has_decimal);
}

TEST(Parser, DecimalPointFlagDistinguishesX1FromX1Dot) {
  Block a = parse_ok("X1");
  Block b = parse_ok("X1.");
  EXPECT_FALSE(a.words[0].has_decimal);
  EXPECT_TRUE(b.words[0].has_decimal);
  EXPECT_DOUBLE_EQ(a.words[0].literal, 1.0);
  EXPECT_DOUBLE_EQ(b.words[0].literal, 1.0);
}

TEST(Parser, TapeMarkProgramNumberBlockSkip) {
  EXPECT_TRUE(parse_ok("%").tape_mark);
  Block o = parse_ok("O1234 (NAME)");
  EXPECT_EQ(o.program_number, 1234);
  EXPECT_FALSE(o.empty);
  Block s = parse_ok("/3 N5 G0 X1.");
  EXPECT_EQ(s.skip_level, 3);
  Block s1 = parse_ok("/G0 X1.");
  EXPECT_EQ(s1.skip_level, 1);
  EXPECT_TRUE(parse_ok("   ").empty);
  EXPECT_TRUE(parse_ok("(only a comment)").empty);
  EXPECT_TRUE(parse_ok("; expect something").empty);
  EXPECT_TRUE(parse_ok("G0 X1.\r").words.size() == 2);
}

TEST(Parser, MacroStatements) {
  Block a = parse_ok("#100 = [1 + 2] * 3");
  EXPECT_EQ(a.kind, StatementKind::Assign);
  Block g = parse_ok("N5 IF [#1 GT 0] GOTO 10");
  EXPECT_EQ(g.kind, StatementKind::IfGoto);
  EXPECT_EQ(g.n_number, 5);
  Block t = parse_ok("IF [#1 EQ #0] THEN #2 = 5");
  EXPECT_EQ(t.kind, StatementKind::IfThen);
  Block w = parse_ok("WHILE [#1 LT 10] DO2");
  EXPECT_EQ(w.kind, StatementKind::While);
  EXPECT_EQ(w.loop_id, 2);
  Block e = parse_ok("END2");
  EXPECT_EQ(e.kind, StatementKind::End);
  EXPECT_EQ(e.loop_id, 2);
  Block d = parse_ok("DO1");
  EXPECT_EQ(d.kind, StatementKind::While);
  EXPECT_EQ(d.cond, -1);
  EXPECT_EQ(parse_ok("GOTO #5").kind, StatementKind::Goto);
  Block arg = parse_ok("G65 P9000 A#1 B-#2 C[#3/2]");
  ASSERT_EQ(arg.words.size(), 5u);
  EXPECT_GE(arg.words[2].expr, 0);
  EXPECT_GE(arg.words[3].expr, 0);
  EXPECT_EQ(arg.nodes[static_cast<size_t>(arg.words[3].expr)].op, Op::Neg);
}

TEST(Parser, ExpressionPrecedenceShape) {
  // 1 + 2 * 3: the root is Add and its right child is Mul (* binds tighter).
  Block b = parse_ok("#1 = 1 + 2 * 3");
  const ExprNode& root = b.nodes[static_cast<size_t>(b.rhs)];
  EXPECT_EQ(root.op, Op::Add);
  EXPECT_EQ(b.nodes[static_cast<size_t>(root.b)].op, Op::Mul);
  // ATAN[a]/[b] is one two-argument node, not ATAN[a] divided by [b].
  Block c = parse_ok("#1 = ATAN[1]/[2] + POW[2, 3] - ATAN[1, 1]");
  const ExprNode& sub = c.nodes[static_cast<size_t>(c.rhs)];
  EXPECT_EQ(sub.op, Op::Sub);
  EXPECT_EQ(c.nodes[static_cast<size_t>(sub.b)].op, Op::Atan2);
  const ExprNode& add = c.nodes[static_cast<size_t>(sub.a)];
  EXPECT_EQ(add.op, Op::Add);
  EXPECT_EQ(c.nodes[static_cast<size_t>(add.a)].op, Op::Atan2);
  EXPECT_EQ(c.nodes[static_cast<size_t>(add.b)].op, Op::Pow);
}

TEST(Parser, ErrorsCarryLineColumnAndAlarm) {
  Diagnostic d = parse_err("G01 X1. (unclosed");
  EXPECT_EQ(d.where.line, 7);
  EXPECT_EQ(d.where.column, 9);
  EXPECT_EQ(d.code, "PV0005");
  d = parse_err("G01 12.5");
  EXPECT_EQ(d.where.column, 5);
  EXPECT_EQ(d.code, "PS0004");
  d = parse_err("G01 X");
  EXPECT_EQ(d.where.column, 5);
  EXPECT_EQ(d.code, "PS0005");
  d = parse_err("#1 = [[[[[[1]]]]]]");
  EXPECT_EQ(d.code, "PS0118");
  d = parse_err("WHILE [1 EQ 1] DO4");
  EXPECT_EQ(d.code, "PS0126");
  d = parse_err("IF [1 EQ 1] X1.");
  EXPECT_EQ(d.code, "PS0125");
  d = parse_err("G01 X1. #1=2");
  EXPECT_EQ(d.code, "PS0127");
  d = parse_err("X1234567890123456.");
  EXPECT_EQ(d.code, "PS0003");
  d = parse_err("G01 X1. $");
  EXPECT_EQ(d.where.column, 9);
}

TEST(Parser, NumbersEqualStrtodOnRandomLiterals) {
  std::mt19937_64 rng(12345);  // seed printed on failure through the literal
  std::uniform_int_distribution<long long> mant(0, 999999999999LL);
  std::uniform_int_distribution<int> frac(0, 10);
  for (int k = 0; k < 20000; ++k) {
    long long m = mant(rng);
    int f = frac(rng);
    std::string digits = std::to_string(m);
    while (static_cast<int>(digits.size()) <= f) digits = "0" + digits;
    std::string lit = digits.substr(0, digits.size() - static_cast<size_t>(f)) + "." +
                      digits.substr(digits.size() - static_cast<size_t>(f));
    if (k % 2) lit = "-" + lit;
    Block b = parse_ok("X" + lit);
    ASSERT_EQ(b.words[0].literal, std::strtod(lit.c_str(), nullptr)) << lit;
  }
}

// The literal scanner reads 8 bytes at a time and, near the end of the
// text, the text's last 8 bytes: every literal length, at every offset, at
// the end of a view cut out of a longer buffer (whose next bytes are digits
// that must not be read), followed by a blank, ';' or a comment. Oracle:
// strtod on the literal alone, columns counted from the line as built.
TEST(Parser, LiteralsEqualStrtodAtEveryOffsetAndAtTheViewEnd) {
  std::mt19937_64 rng(2026);
  const std::string_view suffixes[] = {"", " ", ";", "(C)", " Y1."};
  int checked = 0;
  for (int int_digits = 0; int_digits <= 15; ++int_digits) {
    for (int frac_digits = -1; frac_digits + std::max(int_digits, 0) <= 15; ++frac_digits) {  // -1: no '.'
      if (int_digits == 0 && frac_digits <= 0) continue;  // no digit at all: an alarm, below
      std::string lit = (rng() % 2) ? "-" : "";
      for (int k = 0; k < int_digits; ++k) lit += static_cast<char>('0' + rng() % 10);
      if (frac_digits >= 0) lit += '.';
      for (int k = 0; k < frac_digits; ++k) lit += static_cast<char>('0' + rng() % 10);
      const double want = std::strtod(lit.c_str(), nullptr);
      for (int pad = 0; pad < 9; ++pad) {
        for (std::string_view suffix : suffixes) {
          const std::string head = std::string(static_cast<size_t>(pad), ' ') + "X";
          const std::string line = head + lit + std::string(suffix);
          const std::string buffer = line + "999";  // past the view
          Block b;
          std::vector<Diagnostic> d;
          ASSERT_TRUE(parse_block(std::string_view(buffer.data(), line.size()), 1, "t.nc", b, d)) << line;
          ASSERT_GE(b.words.size(), 1u) << line;
          EXPECT_EQ(b.words[0].literal, want) << line;
          EXPECT_EQ(b.words[0].has_decimal, frac_digits >= 0) << line;
          EXPECT_EQ(b.words[0].column, pad + 1) << line;
          EXPECT_EQ(b.words[0].end_column, static_cast<int>(head.size() + lit.size()) + 1) << line;
          ++checked;
        }
      }
    }
  }
  EXPECT_GT(checked, 5000);
  // 16 digits, wherever they stand: PS0003 at the literal's first character.
  for (const std::string lit : {"1234567890123456", "12345678.90123456", "-.1234567890123456"}) {
    for (int pad = 0; pad < 9; ++pad) {
      const std::string line = std::string(static_cast<size_t>(pad), ' ') + "G1 X" + lit;
      Diagnostic e = parse_err(line);
      EXPECT_EQ(e.code, "PS0003") << line;
      EXPECT_EQ(e.where.column, pad + 5) << line;
    }
  }
}

TEST(Parser, ScanLabel) {
  EXPECT_EQ(scan_label("N120 G01 X1.").n, 120);
  EXPECT_EQ(scan_label("  /2 n7").n, 7);
  EXPECT_EQ(scan_label("O0100 (SUB)").o, 100);
  EXPECT_EQ(scan_label("(N10 in a comment)").n, -1);
  EXPECT_TRUE(scan_label("%").tape_mark);
}

TEST(Parser, WholeTextKeepsCollectingAfterErrors) {
  ParseResult r = parse("G01 X1.\nG01 X\nG02 Y2.\nG01 (x\n", "p.nc");
  EXPECT_EQ(r.diagnostics.size(), 2u);
  EXPECT_EQ(r.diagnostics[0].where.line, 2);
  EXPECT_EQ(r.diagnostics[1].where.line, 4);
}
