#include "AtomicFile.h"

#include "LensError.h"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace lenssim
{
namespace fs = std::filesystem;
namespace
{
std::string uniqueSuffix()
{
  static std::atomic<unsigned> counter{ 0 };
  return std::to_string(::getpid()) + "-" + std::to_string(counter++);
}
}

void writeTextFile(const std::string& path, const std::string& text)
{
  AtomicFile f(path);
  {
    std::ofstream out(f.temporaryPath(), std::ios::binary);
    out << text;
    if (!out)
      throw LensError(path + ": writing failed");
  }
  f.commit();
}

int removeStaleTemporaries(const std::string& target)
{
  const fs::path t(target);
  const std::string head = "." + t.stem().string() + ".tmp-", ext = t.extension().string();
  std::error_code ec;
  int removed = 0;
  for (const auto& e : fs::directory_iterator(t.parent_path().empty() ? fs::path(".") : t.parent_path(), ec))
  {
    const std::string name = e.path().filename().string();
    if (name.compare(0, head.size(), head) != 0 || name.size() < head.size() + ext.size() ||
      name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
      continue;
    const long pid = std::strtol(name.c_str() + head.size(), nullptr, 10);
    // kill(pid, 0) fails with ESRCH for a process that is gone.
    if (pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH))
      continue;
    std::error_code rm;
    if (fs::remove(e.path(), rm))
      ++removed;
  }
  return removed;
}

AtomicFile::AtomicFile(std::string targetPath)
  : mTarget(std::move(targetPath))
{
  fs::path t(mTarget);
  fs::path tmp = t.parent_path() / ("." + t.stem().string() + ".tmp-" + uniqueSuffix() + t.extension().string());
  mTemporary = tmp.string();
}

AtomicFile::~AtomicFile()
{
  if (!mCommitted)
  {
    std::error_code ec;
    fs::remove(mTemporary, ec);
  }
}

void AtomicFile::commit()
{
  std::error_code ec;
  fs::rename(mTemporary, mTarget, ec);
  if (ec)
  {
    throw LensError(mTarget + ": cannot move the finished file into place (" + ec.message() + ")");
  }
  mCommitted = true;
}

std::string stagingFolderFor(const std::string& target)
{
  fs::path t = fs::absolute(target).lexically_normal();
  if (t.filename().empty())
  {
    t = t.parent_path();
  }
  return (t.parent_path() / ("." + t.filename().string() + ".tmp-" + uniqueSuffix())).string();
}

void replaceFolder(const std::string& staged, const std::string& target)
{
  std::error_code ec;
  fs::path t = fs::absolute(target).lexically_normal();
  if (t.filename().empty())
  {
    t = t.parent_path();
  }
  fs::path old;
  if (fs::exists(t, ec))
  {
    old = t.parent_path() / ("." + t.filename().string() + ".old-" + uniqueSuffix());
    fs::rename(t, old, ec);
    if (ec)
    {
      throw LensError(target + ": cannot move the old folder aside (" + ec.message() + ")");
    }
  }
  fs::rename(staged, t, ec);
  if (ec)
  {
    if (!old.empty())
    {
      std::error_code ignored;
      fs::rename(old, t, ignored);
    }
    throw LensError(target + ": cannot move the finished folder into place (" + ec.message() + ")");
  }
  if (!old.empty())
  {
    fs::remove_all(old, ec);
  }
}

} // namespace lenssim
