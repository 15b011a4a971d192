#include "Progress.h"

#include <cstdio>
#include <unistd.h>

namespace lenssim
{
Progress::Progress(std::string label)
  : mLabel(std::move(label)), mTerminal(::isatty(STDERR_FILENO) == 1), mStart(std::chrono::steady_clock::now())
{
}

Progress::~Progress()
{
  finish();
}

void Progress::update(size_t done, size_t total)
{
  if (!mTerminal || total == 0)
    return;
  const int percent = static_cast<int>(100 * done / total);
  if (percent == mLastPercent)
    return;
  // Only once the work has run a little: short jobs print nothing.
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - mStart).count();
  if (!mShown && elapsed < 0.3 && done < total)
    return;
  mLastPercent = percent;
  mShown = true;
  const int width = 30, filled = width * percent / 100;
  std::fprintf(stderr, "\r%s [%.*s%*s] %3d%% (%zu/%zu)", mLabel.c_str(), filled,
    "##############################", width - filled, "", percent, done, total);
  std::fflush(stderr);
}

void Progress::finish()
{
  if (mShown)
  {
    std::fprintf(stderr, "\n");
    mShown = false;
  }
}
} // namespace lenssim
