#pragma once
// Sanitizer builds only: keep shared libraries loaded for the life of the
// process. Mesa's GL driver (and OpenImageIO's plugins) are dlclose()d at
// exit; LeakSanitizer then cannot name the module of what they allocated
// ("<unknown module>"), so no suppression can match Mesa's own allocations.
// With dlclose a no-op the frames keep their library names and
// Testing/sanitizer-suppressions.txt names them. Included by exactly one
// source file of each executable that renders.
#if defined(__SANITIZE_ADDRESS__)
extern "C" int dlclose(void*)
{
  return 0;
}
#endif
