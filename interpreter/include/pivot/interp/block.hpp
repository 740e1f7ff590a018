#pragma once
// Lexing and parsing of one NC block (one line) into a Block with spans.
// A Block is a reusable buffer: parse_block() clears and refills it without
// releasing capacity, so the streaming hot path does not allocate.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "pivot/diag/diagnostic.hpp"

namespace pivot::interp {

/// Expression node in a Block's arena (Macro B). Children are arena indices.
enum class Op : uint8_t {
  Number,
  Var,  // Var: variable whose number is child a
  Neg,
  Add,
  Sub,
  Mul,
  Div,
  Mod,
  And,
  Or,
  Xor,
  Eq,
  Ne,
  Gt,
  Ge,
  Lt,
  Le,
  Sin,
  Cos,
  Tan,
  Asin,
  Acos,
  Atan,
  Atan2,
  Sqrt,
  Abs,
  Round,
  Fix,
  Fup,
  Ln,
  Exp,
  Pow,
  Bin,
  Bcd
};

struct ExprNode {
  Op op = Op::Number;
  double number = 0.0;
  int32_t a = -1, b = -1;
  int32_t column = 0;  // 1-based column of the node's first character
};

/// One address word, e.g., X#1, X[#1+2].
struct Word {
  char letter = 0;            // upper case
  bool has_decimal = false;   // literal written with a decimal point
  bool negative_var = false;  // "-#1" form folded into the expression
  int32_t expr = -1;          // arena root, or -1 for a literal
  double literal = 0.0;       // the literal as written (no unit scaling)
  int32_t column = 0;         // 1-based column of the letter
  int32_t end_column = 0;     // column one past the word
};

enum class StatementKind : uint8_t {
  Nc,      // ordinary words
  Assign,  // #i = expr (lhs = variable-number expression)
  IfGoto,  // IF [cond] GOTO target
  IfThen,  // IF [cond] THEN #i = expr
  While,   // WHILE [cond] DOm  (cond = -1 for a bare DOm)
  End,     // ENDm
  Goto,    // GOTO target
  Popen,   // POPEN: open the external output device
  Pclos,   // PCLOS: close it
  Dprnt    // DPRNT[text #var[ab] ...]: print one line to it (print_items)
};

/// One item of a DPRNT statement: literal text (Block::print_text from
/// `text_begin`, `text_len` characters; '*' already turned into a blank) or
/// a variable printed with `int_digits` integer and `dec_digits` decimal
/// digits (`[ab]` after the variable).
struct PrintItem {
  bool is_var = false;
  int32_t expr = -1;  // is_var: the Var node
  uint8_t int_digits = 0, dec_digits = 0;
  uint32_t text_begin = 0, text_len = 0;
  int32_t column = 0;
};

struct Block {
  int line = 0;        // 1-based source line
  int skip_level = 0;  // 0 none, 1..9 for "/", "/n" ("/" = 1)
  int skip_column = 0;
  bool tape_mark = false;    // a '%' line
  bool empty = true;         // nothing but comments / blanks
  long program_number = -1;  // O-number on this line, or -1
  long n_number = -1;        // N on this line, or -1
  int n_column = 0;
  StatementKind kind = StatementKind::Nc;
  int32_t lhs = -1;     // Assign/IfThen: variable-number expression
  int32_t rhs = -1;     // Assign/IfThen: value expression
  int32_t cond = -1;    // IfGoto/IfThen/While
  int32_t target = -1;  // IfGoto/Goto: sequence-number expression
  int loop_id = 0;      // While/End: m
  int statement_column = 0;
  std::vector<Word> words;
  std::vector<ExprNode> nodes;         // expression arena
  std::string first_comment;           // text inside the first ( ) on the line
  std::string tag;                     // NAME of a "(TAG NAME)" comment on the line, empty if none
  std::vector<PrintItem> print_items;  // Dprnt
  std::string print_text;              // Dprnt literal text

  void clear() {
    line = 0;
    skip_level = 0;
    skip_column = 0;
    tape_mark = false;
    empty = true;
    program_number = -1;
    n_number = -1;
    n_column = 0;
    kind = StatementKind::Nc;
    lhs = rhs = cond = target = -1;
    loop_id = 0;
    statement_column = 0;
    words.clear();
    nodes.clear();
    first_comment.clear();
    tag.clear();
    print_items.clear();
    print_text.clear();
  }
};

/// Parse one line (without its line terminator) into `out`. On error returns
/// false and appends diagnostics at `file:line:column`; `out` is then
/// unusable. `file` is only used in diagnostics. Never throws on bad text.
bool parse_block(std::string_view text, int line, const std::string& file, Block& out,
                 std::vector<Diagnostic>& diagnostics);

/// Whole-text convenience for tests and tools (not the streaming path).
struct ParseResult {
  std::vector<Block> blocks;
  std::vector<Diagnostic> diagnostics;
};
ParseResult parse(std::string_view text, const std::string& file);

/// Cheap pre-scan used by GOTO / program search: the N number and O number
/// at the start of a line (after blanks and a block-skip slash), or -1.
struct LineLabel {
  long n = -1;
  long o = -1;
  bool tape_mark = false;
};
LineLabel scan_label(std::string_view text);

}  // namespace pivot::interp
