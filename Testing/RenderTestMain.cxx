// main() of tests that render: Debian's VTK renders through GLX, so they need
// an X display. Without one they exit 125, which CTest reports as skipped
// (SKIP_RETURN_CODE); .ci/run runs the suite under Xvfb and fails on skips.
#include <gtest/gtest.h>
// After gtest: Xlib defines macros (None, Bool) that clash with it.
#include <X11/Xlib.h>

#include "../Application/SanitizerDlcloseShim.h"

#include <cstdlib>
#include <cstdio>

int main(int argc, char** argv)
{
  ::testing::InitGoogleTest(&argc, argv);
  if (::testing::GTEST_FLAG(list_tests))
    return RUN_ALL_TESTS();
  const char* display = std::getenv("DISPLAY");
  Display* d = display ? XOpenDisplay(display) : nullptr;
  if (!d)
  {
    std::printf("no X display reachable: render test skipped\n");
    return 125;
  }
  // Kept open until the tests end: an X server started without -noreset
  // resets when its last client leaves, and a window opened during the reset
  // fails ("bad X server connection"), which made these tests flaky.
  const int rc = RUN_ALL_TESTS();
  XCloseDisplay(d);
  return rc;
}
