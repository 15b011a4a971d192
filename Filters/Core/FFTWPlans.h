#pragma once
// FFTW plans shared by the core (wavefront-to-PSF and the convolution
// engine). Planning is not thread-safe and costs time, so plans are made once
// per size and kind, under a lock, and executed with FFTW's new-array
// interface on buffers from fftwf_malloc (the alignment they were planned
// with). At exit every plan is destroyed and FFTW's planner memory released.
#include <fftw3.h>

#include <string>

namespace lenssim
{
enum class FFTKind
{
  Complex2DForward, // c2c, in place
  RealToComplex2D,  // r2c
  ComplexToReal2D,  // c2r
  // The two passes of a 2D c2r, apart (the engine weights rows between
  // them): `cols` interleaved columns of `rows` complex numbers (stride
  // cols), inverse c2c in place; and one row's c2r of `cols` reals
  // (rows = 1). And those of a 2D r2c: one row's r2c, then the columns'
  // forward c2c in place.
  ComplexColumnsBackward,
  ComplexToRealRow,
  ComplexColumnsForward,
  RealToComplexRow,
  // The columns' inverse out of place, into rows of paddedColumns(cols)
  // (aligned, so that each row takes the row plan where it lies: adaptive's
  // terms had copied every row out for it).
  ComplexColumnsBackwardPadded
};
// The row stride ComplexColumnsBackwardPadded writes: cols rounded up to 8
// complex numbers (64 bytes).
inline int paddedColumns(int cols)
{
  return (cols + 7) / 8 * 8;
}

// The plan for an n x n transform of that kind. `measure` asks FFTW to time
// candidate algorithms once (fast transforms for the engine); otherwise the
// plan is estimated (the generator's sizes vary per PSF).
fftwf_plan fftwPlan(FFTKind kind, int n, bool measure);
// The same for a rows x cols transform (the engine's per-tile sizes).
fftwf_plan fftwPlan(FFTKind kind, int rows, int cols, bool measure);

// Measure plans once per machine, not once per run: FFTW's wisdom is read
// from `path` before the next plan is made and written back (to a temporary
// file, then renamed) whenever a measured plan was new. An unreadable or
// foreign file only means FFTW measures again; a file that cannot be written
// is skipped silently (the run does not need it).
void useFFTWWisdomFile(const std::string& path);
// How many times this process has written the wisdom file (for tests).
size_t fftwWisdomWrites();

// Sizes FFTW handles fast: even, 2^a 3^b 5^c 7^d, at least `n`.
int fftFriendlySize(int n);
} // namespace lenssim
