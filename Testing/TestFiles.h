#pragma once
// Small file helpers shared by tests: a fresh private folder, a file's text.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

namespace lenssim::test
{
// An empty folder under the temporary directory, unique to this process.
inline std::filesystem::path freshDir(const std::string& name)
{
  const auto d = std::filesystem::temp_directory_path() / ("lenssim-" + name + "-" + std::to_string(getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline std::string readText(const std::filesystem::path& p)
{
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
} // namespace lenssim::test
