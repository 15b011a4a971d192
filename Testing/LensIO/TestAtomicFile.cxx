#include "AtomicFile.h"
#include "TestLenses.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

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
