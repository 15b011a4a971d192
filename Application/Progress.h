#pragma once
// Progress of long work on standard error: a bar on a terminal, nothing when
// standard error is a file or pipe (logs stay clean).
#include <chrono>
#include <cstddef>
#include <string>

namespace lenssim
{
class Progress
{
public:
  explicit Progress(std::string label);
  ~Progress();
  void update(size_t done, size_t total);
  void finish();

private:
  std::string mLabel;
  bool mTerminal;
  bool mShown = false;
  int mLastPercent = -1;
  std::chrono::steady_clock::time_point mStart;
};
} // namespace lenssim
