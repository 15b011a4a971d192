#pragma once
// Debian's VTK renders through GLX only, so rendering needs an X display.
// Where none is reachable (SSH, CI, a fresh machine), lenssim starts a
// private Xvfb for its own run and stops it when done, so `lenssim render`
// and the default job work without any wrapper.
#include <string>

namespace lenssim
{
class HeadlessDisplay
{
public:
  // Uses $DISPLAY if an X server answers there; else starts Xvfb (throws
  // LensError if it cannot). `allowStart` false: only checks.
  explicit HeadlessDisplay(bool allowStart = true);
  ~HeadlessDisplay();
  HeadlessDisplay(const HeadlessDisplay&) = delete;
  HeadlessDisplay& operator=(const HeadlessDisplay&) = delete;

  bool started() const { return mPid > 0; }
  const std::string& display() const { return mDisplay; }

  // True if an X server answers at `display` (":0", "localhost:10.0", ...).
  static bool reachable(const std::string& display);

private:
  int mPid = -1;
  std::string mDisplay;
};
} // namespace lenssim
