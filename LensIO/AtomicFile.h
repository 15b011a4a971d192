#pragma once
// Write-then-rename: an output is written under a temporary name in the same
// folder and renamed over the target only when complete, so an interrupted
// run leaves either the old file or the new one, never half of one. The
// temporary is removed if commit() is never reached.
#include <string>

namespace lenssim
{
class AtomicFile
{
public:
  explicit AtomicFile(std::string targetPath);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Same folder and extension as the target (image writers pick the format
  // from the extension).
  const std::string& temporaryPath() const { return mTemporary; }
  void commit();

private:
  std::string mTarget;
  std::string mTemporary;
  bool mCommitted = false;
};

// Writes `text` to `path` through an AtomicFile; LensError naming the path
// if it cannot.
void writeTextFile(const std::string& path, const std::string& text);

// Replaces the folder `target` by the complete folder `staged` (a sibling):
// the old folder, if any, is moved aside first and removed after.
void replaceFolder(const std::string& staged, const std::string& target);

// Removes what killed writers of `target` left: its temporaries whose
// process is gone (a temporary names its writer's process id). Returns how
// many were removed.
int removeStaleTemporaries(const std::string& target);

// A fresh sibling folder name for staging `target`.
std::string stagingFolderFor(const std::string& target);

} // namespace lenssim
