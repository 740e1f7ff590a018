// Locked means locked (issue 15 §1-2): parameter write enable is an operator
// action that no NC program, `params set` or tool can take; refused attempts
// are logged; a hand edit of the protected page is detected on the next
// load; the audit log records a change only once the file holds it; a save
// without changes writes nothing (so it cannot revert a concurrent change).

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "pivot/app/params_cli.hpp"
#include "pivot/app/run.hpp"
#include "pivot/params/store.hpp"

namespace fs = std::filesystem;
using pivot::app::ParamsAction;

namespace {

class Lock : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::chdir(PIVOT_SOURCE_DIR), 0);  // machines/ by name
    dir_ = fs::temp_directory_path() / ("pivot_lock_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    p_ = dir_ / "m.params";
    ASSERT_EQ(cli(ParamsAction::Show), 0) << err_;  // created from the machine, PWE off
  }
  void TearDown() override { fs::remove_all(dir_); }

  int cli(ParamsAction action, std::vector<std::string> set = {}) {
    pivot::app::ParamsRequest r;
    r.action = action;
    r.params = p_.string();
    r.machine = "bc-trunnion";
    r.assignments = std::move(set);
    r.time = "2026-12-16T00:00:00Z";
    std::ostringstream out, err;
    const int code = pivot::app::run_params(r, out, err);
    out_ = out.str();
    err_ = err.str();
    return code;
  }
  int run(const std::string& text) {
    EXPECT_EQ(::chdir(PIVOT_SOURCE_DIR), 0);
    const fs::path prog = dir_ / "p.nc";
    std::ofstream(prog) << text;
    pivot::app::RunRequest rq;
    rq.program = prog;
    rq.machine = "bc-trunnion";
    rq.params = p_;
    rq.quiet = true;
    std::ostringstream out, err;
    const int code = pivot::app::run_program(rq, out, err);
    err_ = err.str();
    return code;
  }
  pivot::params::Store load(std::vector<pivot::Diagnostic>& d) {
    pivot::params::Store s;
    EXPECT_TRUE(s.load(p_, d)) << (d.empty() ? "" : format(d[0]));
    return s;
  }
  static std::string slurp(const fs::path& f) {
    std::ifstream in(f);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  std::string log() const { return slurp(p_.string() + ".log"); }
  void edit(const std::string& from, const std::string& to) {
    std::string t = slurp(p_);
    const size_t at = t.find(from);
    ASSERT_NE(at, std::string::npos) << t;
    t.replace(at, from.size(), to);
    std::ofstream(p_) << t;
  }

  fs::path dir_, p_;
  std::string out_, err_;
};

}  // namespace

TEST_F(Lock, AnNcProgramCannotUnlockThePage) {
  const std::string before = slurp(p_);
  EXPECT_EQ(run("G21 G90\nG10 L52\nN8000 R1\nN19700 R-299.\nG11\nM30\n"), 1);
  EXPECT_NE(err_.find("p.nc:3:1: error: PV0007 No. 8000#0 (parameter write enable) is switched only by an operator"),
            std::string::npos)
      << err_;
  std::vector<pivot::Diagnostic> d;
  const pivot::params::Store s = load(d);
  EXPECT_FALSE(s.pwe());
  EXPECT_EQ(s.value(19700), -300.0);
  EXPECT_EQ(slurp(p_), before);
  // The attempt is in the log, with its source line.
  EXPECT_NE(log().find("p.nc:3 PWE 0 -> 1 refused: parameter write enable is switched only by an operator"),
            std::string::npos)
      << log();
}

TEST_F(Lock, AProgramWritesOnlyWhileAnOperatorHasUnlocked) {
  ASSERT_EQ(cli(ParamsAction::Unlock), 0);
  ASSERT_EQ(run("G10 L52\nN19700 R-299.\nG11\nM30\n"), 0) << err_;
  // ...and cannot lock it either: PWE is the operator's switch both ways.
  EXPECT_EQ(run("G10 L52\nN8000 R0\nG11\nM30\n"), 1);
  std::vector<pivot::Diagnostic> d;
  const pivot::params::Store s = load(d);
  EXPECT_EQ(s.value(19700), -299.0);
  EXPECT_TRUE(s.pwe());
}

TEST_F(Lock, ParamsSetDoesNotUnlockAndWriteInOneCommand) {
  const std::string before = slurp(p_);
  EXPECT_EQ(cli(ParamsAction::Set, {"8000#0=1", "19700=-299.998"}), 1);
  EXPECT_NE(err_.find("is switched only by an operator, as its own step: `pivot params unlock`"), std::string::npos)
      << err_;
  EXPECT_EQ(cli(ParamsAction::Set, {"8000=10000000"}), 1);
  EXPECT_EQ(cli(ParamsAction::Set, {"19700=-299.998"}), 1);
  EXPECT_NE(err_.find("No. 19700 is protected"), std::string::npos) << err_;
  EXPECT_EQ(slurp(p_), before);
  const std::string l = log();
  EXPECT_NE(l.find("CLI params set PWE 0 -> 1 refused"), std::string::npos) << l;
  EXPECT_NE(l.find("CLI params set No.19700 -300 -> -299.998 refused: parameter write enable is off"),
            std::string::npos)
      << l;
  // The explicit step works.
  ASSERT_EQ(cli(ParamsAction::Unlock), 0);
  ASSERT_EQ(cli(ParamsAction::Set, {"19700=-299.998"}), 0) << err_;
  ASSERT_EQ(cli(ParamsAction::Lock), 0);
}

TEST_F(Lock, AHandEditOfTheProtectedPageIsDetectedAndCanBeAccepted) {
  edit("N19700 P-300", "N19700 P-299.5");
  pivot::params::Store s;
  std::vector<pivot::Diagnostic> d;
  EXPECT_FALSE(s.load(p_, d));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NE(format(d[0]).find("was changed outside pivot: it does not match its seal"), std::string::npos)
      << format(d[0]);
  EXPECT_EQ(cli(ParamsAction::Show), 1);
  EXPECT_EQ(run("M30\n"), 1);
  ASSERT_EQ(cli(ParamsAction::Accept), 0) << err_;
  d.clear();
  EXPECT_EQ(load(d).value(19700), -299.5);
  EXPECT_NE(log().find("CLI params accept (seal "), std::string::npos) << log();
  EXPECT_NE(log().find("ACCEPT protected page changed outside pivot"), std::string::npos) << log();
}

TEST_F(Lock, AHandEditOfTheLockStateIsDetected) {
  edit("pwe 0", "pwe 1");
  pivot::params::Store s;
  std::vector<pivot::Diagnostic> d;
  EXPECT_FALSE(s.load(p_, d));
  // Undone, the page matches its seal again.
  edit("pwe 1", "pwe 0");
  d.clear();
  EXPECT_TRUE(s.load(p_, d));
}

TEST_F(Lock, TheLogRecordsNoChangeThatDidNotHappen) {
  ASSERT_EQ(cli(ParamsAction::Unlock), 0);
  std::vector<pivot::Diagnostic> d;
  pivot::params::Store s = load(d);
  const std::string log_before = log();
  ASSERT_EQ(s.set(19700, -299.0, pivot::params::Source{"test", "T"}), pivot::params::WriteStatus::Ok);
  // The file cannot be replaced (its path is now a non-empty directory):
  // the save fails, and neither the file nor the log claims the change.
  const fs::path real = dir_ / "real.params";
  fs::rename(p_, real);
  fs::create_directories(p_ / "x");
  EXPECT_FALSE(s.save(p_, d));
  EXPECT_EQ(log(), log_before);
  fs::remove_all(p_);
  fs::rename(real, p_);
  d.clear();
  EXPECT_EQ(load(d).value(19700), -300.0);
}

TEST_F(Lock, AJournalLeftByAKilledSaveIsSettled) {
  ASSERT_EQ(cli(ParamsAction::Unlock), 0);
  std::vector<pivot::Diagnostic> d;
  pivot::params::Store s = load(d);
  ASSERT_EQ(s.set(19700, -299.0, pivot::params::Source{"test", "T"}), pivot::params::WriteStatus::Ok);
  // Killed after the file was replaced, before the log and seal: simulate
  // by writing what save() writes up to that point.
  const std::string journal = "seal " + s.seal() + "\nT test No.19700 -300 -> -299\n";
  std::ofstream(p_.string() + ".pending") << journal;
  std::ofstream(p_, std::ios::trunc) << s.to_text();
  d.clear();
  pivot::params::Store back = load(d);  // the journal's seal vouches for the file
  EXPECT_EQ(back.value(19700), -299.0);
  ASSERT_TRUE(back.save(p_, d));  // settles: logs the journal's entry once
  EXPECT_FALSE(fs::exists(p_.string() + ".pending"));
  EXPECT_NE(log().find("T test No.19700 -300 -> -299\n"), std::string::npos) << log();
  // A journal whose save never reached the file is dropped, not logged.
  std::ofstream(p_.string() + ".pending") << "seal 0000000000000000\nT test No.19701 -200 -> -1\n";
  d.clear();
  pivot::params::Store again = load(d);
  ASSERT_EQ(again.set(19702, -449.0, pivot::params::Source{"test", "T"}), pivot::params::WriteStatus::Ok);
  ASSERT_TRUE(again.save(p_, d));
  EXPECT_EQ(log().find("No.19701 -200 -> -1"), std::string::npos) << log();
}

TEST_F(Lock, ASaveWithoutChangesWritesNothingAndRevertsNothing) {
  std::vector<pivot::Diagnostic> d;
  pivot::params::Store stale = load(d);
  // Meanwhile an operator unlocks the page.
  ASSERT_EQ(cli(ParamsAction::Unlock), 0);
  struct stat before {};
  ASSERT_EQ(::stat(p_.c_str(), &before), 0);
  ASSERT_TRUE(stale.save(p_, d));  // the stale store changed nothing
  struct stat after {};
  ASSERT_EQ(::stat(p_.c_str(), &after), 0);
  EXPECT_EQ(before.st_ino, after.st_ino);
  d.clear();
  EXPECT_TRUE(load(d).pwe());
}
