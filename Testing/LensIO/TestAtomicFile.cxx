#include "AtomicFile.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

using namespace lenssim;
namespace fs = std::filesystem;

TEST(AtomicFile, UncommittedLeavesTargetUntouched)
{
  test::TempDir dir;
  const std::string target = dir.str("out.txt");
  std::ofstream(target) << "old";
  {
    AtomicFile f(target);
    std::ofstream(f.temporaryPath()) << "half";
    EXPECT_EQ(fs::path(f.temporaryPath()).parent_path(), fs::path(target).parent_path());
    EXPECT_EQ(fs::path(f.temporaryPath()).extension(), ".txt");
  } // never committed: an interrupted write
  std::ifstream in(target);
  std::string s;
  in >> s;
  EXPECT_EQ(s, "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(AtomicFile, CommitReplaces)
{
  test::TempDir dir;
  const std::string target = dir.str("out.txt");
  std::ofstream(target) << "old";
  {
    AtomicFile f(target);
    std::ofstream(f.temporaryPath()) << "new";
    f.commit();
  }
  std::ifstream in(target);
  std::string s;
  in >> s;
  EXPECT_EQ(s, "new");
}

TEST(AtomicFile, ReplaceFolderSwapsWholeFolder)
{
  test::TempDir dir;
  const std::string target = dir.str("model");
  fs::create_directories(target);
  std::ofstream(target + "/stale.txt") << "x";
  const std::string staged = stagingFolderFor(target);
  fs::create_directories(staged);
  std::ofstream(staged + "/fresh.txt") << "y";
  replaceFolder(staged, target);
  EXPECT_TRUE(fs::exists(target + "/fresh.txt"));
  EXPECT_FALSE(fs::exists(target + "/stale.txt"));
  EXPECT_FALSE(fs::exists(staged));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(AtomicFile, StaleTemporariesOfGoneWritersAreRemoved)
{
  test::TempDir dir;
  const std::string target = dir.str("frame.png");
  // Process ids above the kernel's limit (at most 2^22) are never alive.
  std::ofstream(dir.str(".frame.tmp-999999999-0.png")) << "half";
  const std::string mine = dir.str(".frame.tmp-" + std::to_string(::getpid()) + "-7.png");
  std::ofstream(mine) << "being written";
  std::ofstream(dir.str(".other.tmp-999999999-0.png")) << "another target's";
  EXPECT_EQ(removeStaleTemporaries(target), 1);
  EXPECT_FALSE(std::filesystem::exists(dir.str(".frame.tmp-999999999-0.png")));
  EXPECT_TRUE(std::filesystem::exists(mine)); // a live writer's
  EXPECT_TRUE(std::filesystem::exists(dir.str(".other.tmp-999999999-0.png")));
}
