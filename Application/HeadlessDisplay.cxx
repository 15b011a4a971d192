#include "HeadlessDisplay.h"

#include "LensError.h"

#include <X11/Xlib.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace lenssim
{
bool HeadlessDisplay::reachable(const std::string& display)
{
  if (display.empty())
    return false;
  Display* d = XOpenDisplay(display.c_str());
  if (!d)
    return false;
  XCloseDisplay(d);
  return true;
}

HeadlessDisplay::HeadlessDisplay(bool allowStart)
{
  const char* env = std::getenv("DISPLAY");
  if (env && reachable(env))
  {
    mDisplay = env;
    return;
  }
  if (!allowStart)
    throw LensError(std::string("no X display reachable") + (env ? std::string(" at DISPLAY=") + env : "") +
      "; `lenssim view` needs one (use `lenssim render` for headless output)");
  // Xvfb writes the display number it chose to the -displayfd pipe.
  int fds[2];
  if (pipe(fds) != 0)
    throw LensError("cannot start Xvfb: pipe failed");
  const pid_t pid = fork();
  if (pid < 0)
    throw LensError("cannot start Xvfb: fork failed");
  if (pid == 0)
  {
    close(fds[0]);
    const int devnull = open("/dev/null", O_RDWR);
    if (devnull >= 0)
    {
      dup2(devnull, 0);
      dup2(devnull, 1);
      dup2(devnull, 2);
    }
    const std::string fd = std::to_string(fds[1]);
    execlp("Xvfb", "Xvfb", "-displayfd", fd.c_str(), "-screen", "0", "2048x2048x24", "-nolisten", "tcp", "-noreset",
      static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[1]);
  mPid = pid;
  std::string number;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (std::chrono::steady_clock::now() < deadline)
  {
    pollfd p{ fds[0], POLLIN, 0 };
    if (poll(&p, 1, 200) > 0)
    {
      char buf[32];
      const ssize_t n = read(fds[0], buf, sizeof buf);
      if (n <= 0)
        break;
      number.append(buf, static_cast<size_t>(n));
      if (number.find('\n') != std::string::npos)
        break;
    }
    int status;
    if (waitpid(pid, &status, WNOHANG) == pid)
    {
      mPid = -1;
      break;
    }
  }
  close(fds[0]);
  while (!number.empty() && (number.back() == '\n' || number.back() == ' '))
    number.pop_back();
  if (mPid < 0 || number.empty())
  {
    if (mPid > 0)
      kill(mPid, SIGTERM);
    mPid = -1;
    throw LensError("no X display and Xvfb could not be started (install the Debian package xvfb, or set DISPLAY)");
  }
  mDisplay = ":" + number;
  setenv("DISPLAY", mDisplay.c_str(), 1);
}

HeadlessDisplay::~HeadlessDisplay()
{
  if (mPid > 0)
  {
    kill(mPid, SIGTERM);
    int status;
    for (int i = 0; i < 50 && waitpid(mPid, &status, WNOHANG) == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (waitpid(mPid, &status, WNOHANG) == 0)
    {
      kill(mPid, SIGKILL);
      waitpid(mPid, &status, 0);
    }
  }
}
} // namespace lenssim
