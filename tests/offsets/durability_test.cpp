// Nothing a user stored is lost (issue 15 §2): concurrent runs serialise on
// the stored files, a save keeps the file's mode and writes through a
// symbolic link, and temp files of killed saves are removed by the next save.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "pivot/offsets/file_lock.hpp"
#include "pivot/offsets/store.hpp"

namespace fs = std::filesystem;

namespace {

const std::string kPivot = PIVOT_BINARY_DIR "/tools/pivot";

class Durability : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("pivot_durability_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  int sh(const std::string& script) {
    const std::string cmd =
        "cd '" PIVOT_SOURCE_DIR "' && { " + script + " ; } >'" + (dir_ / "out").string() + "' 2>&1 </dev/null";
    const int st = std::system(cmd.c_str());
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  }
  std::string slurp(const fs::path& p) const {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  std::string at(const std::string& n) const { return (dir_ / n).string(); }
  fs::path dir_;
};

}  // namespace

TEST_F(Durability, ConcurrentRunsLoseNoUpdate) {
  ASSERT_EQ(sh("'" + kPivot + "' offsets set --machine bc-trunnion --offsets " + at("f") + " 'var 500 0'"), 0)
      << slurp(dir_ / "out");
  std::ofstream(dir_ / "inc.nc") << "#500=#500+1\nM30\n";
  // 10 pairs: twenty runs at once, each a read-modify-write of #500.
  const std::string one = "'" + kPivot + "' run " + at("inc.nc") + " --machine bc-trunnion --offsets " + at("f");
  ASSERT_EQ(sh("pids=''; for i in $(seq 20); do " + one +
               " & pids=\"$pids $!\"; done; rc=0; for p in $pids; do "
               "wait $p || rc=1; done; exit $rc"),
            0)
      << slurp(dir_ / "out");
  EXPECT_NE(slurp(dir_ / "f").find("var 500 20\n"), std::string::npos) << slurp(dir_ / "f");
}

TEST_F(Durability, ALockedFileMakesTheSecondCommandWait) {
  pivot::offsets::FileLock a, b;
  std::string e;
  ASSERT_EQ(a.try_acquire(dir_ / "f", e), pivot::offsets::FileLock::Status::Acquired) << e;
  EXPECT_EQ(b.try_acquire(dir_ / "f", e), pivot::offsets::FileLock::Status::Busy);
  ASSERT_EQ(sh("PIVOT_LOCK_TIMEOUT_S=0.2 '" + kPivot + "' offsets set --machine bc-trunnion --offsets " + at("f") +
               " 'var 500 1'"),
            1);
  EXPECT_NE(slurp(dir_ / "out").find("still in use by another pivot command"), std::string::npos)
      << slurp(dir_ / "out");
  EXPECT_FALSE(fs::exists(dir_ / "f"));
  a.release();
  EXPECT_EQ(b.try_acquire(dir_ / "f", e), pivot::offsets::FileLock::Status::Acquired);
}

TEST_F(Durability, ASaveKeepsTheModeAndWritesThroughALink) {
  pivot::offsets::Store s({"X", "Y", "Z"}, {false, false, false});
  std::vector<pivot::Diagnostic> d;
  ASSERT_TRUE(s.save(dir_ / "real", d));
  ::chmod(at("real").c_str(), 0600);
  fs::create_symlink("real", dir_ / "link");
  s.set_common(500, pivot::offsets::MacroValue{2.5, false});
  ASSERT_TRUE(s.save(dir_ / "link", d));
  EXPECT_TRUE(fs::is_symlink(dir_ / "link"));
  EXPECT_NE(slurp(dir_ / "real").find("var 500 2.5"), std::string::npos);
  struct stat st {};
  ASSERT_EQ(::stat(at("real").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
}

TEST_F(Durability, TempFilesOfKilledSavesAreRemoved) {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);  // its pid now belongs to no process
  const fs::path stale = dir_ / ("f.tmp." + std::to_string(child) + ".0");
  const fs::path live = dir_ / ("f.tmp." + std::to_string(::getppid()) + ".0");
  std::ofstream(stale) << "half";
  std::ofstream(live) << "in progress";
  pivot::offsets::Store s({"X", "Y", "Z"}, {false, false, false});
  std::vector<pivot::Diagnostic> d;
  ASSERT_TRUE(s.save(dir_ / "f", d));
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));  // its process is alive: maybe a save under way
}

TEST_F(Durability, AnOutputThatIsAnInputOfTheRunIsRefused) {
  std::ofstream(dir_ / "p.nc") << "G21 G90\nG0 X1.\nM30\n";
  ASSERT_EQ(sh("'" + kPivot + "' offsets set --machine mill-3axis --offsets " + at("f") + " 'var 500 7'"), 0);
  const std::string program = slurp(dir_ / "p.nc"), offsets = slurp(dir_ / "f");
  const std::string run = "'" + kPivot + "' run " + at("p.nc") + " --machine mill-3axis --offsets " + at("f");
  EXPECT_EQ(sh(run + " --trace " + at("p.nc")), 2);
  EXPECT_NE(slurp(dir_ / "out").find("error: --trace " + at("p.nc") + " is the program of this run"), std::string::npos)
      << slurp(dir_ / "out");
  EXPECT_EQ(sh(run + " --state-json " + at("./f")), 2);
  EXPECT_NE(slurp(dir_ / "out").find("is --offsets of this run"), std::string::npos) << slurp(dir_ / "out");
  EXPECT_EQ(slurp(dir_ / "p.nc"), program);
  EXPECT_EQ(slurp(dir_ / "f"), offsets);
}
