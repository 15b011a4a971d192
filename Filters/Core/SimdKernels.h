#pragma once
// The convolution engine's inner loops in three builds, chosen at run time:
// scalar (any x86-64), AVX2 with FMA, AVX-512F. One binary runs on
// baseline x86-64 and uses what the processor has; LENSSIM_SIMD=scalar,
// avx2 or avx512 forces a path (tests compare every path with the scalar
// one; a path the processor lacks is refused by name). Results differ
// between paths by float rounding only (FMA rounds once where the scalar
// path rounds twice); on one path they are the same bit for bit.
#include <cstddef>
#include <cstdint>
#include <string>

// x86 processors, where the vector paths exist: a file with vector code
// includes <immintrin.h> under this.
#if defined(__x86_64__) || defined(__i386__)
#define LENSSIM_X86 1
#endif

namespace lenssim
{
enum class SimdPath
{
  Scalar,
  AVX2,
  AVX512
};

// The path in use: LENSSIM_SIMD if set (LensError for an unknown name or one
// the processor cannot run), else AVX2 where the processor has it (faster
// here than AVX-512 on these memory-bound loops: Benchmarks.md), else
// AVX-512, else scalar.
SimdPath simdPath();
const char* simdPathName(SimdPath p);
// Whether this processor can run the path.
bool simdPathSupported(SimdPath p);
// For tests: use this path from now on (LensError if unsupported).
void setSimdPath(SimdPath p);

// d = a * b, or d += a * b with `accumulate`, over n interleaved complex
// numbers (re, im pairs).
void complexMultiply(const float* a, const float* b, float* d, size_t n, bool accumulate);
// d[i] += w[i] * s[i] for i < n.
void multiplyAdd(float* d, const float* w, const float* s, size_t n);
// d[i] += v * s[i] for i < n (one weight for the whole run).
void scaleAdd(float* d, float v, const float* s, size_t n);
// The OR over i < n of pair(t[i]) << i0[i], where pair(t) = (t != 1) | (t
// != 0) << 1 (NaN counting as different from both) and the i-th element's
// i0 and t lie `stride` 32-bit words after the previous one's (an array of
// structs): the depth planes that weigh at n pixels, as bits. Every i0 must
// be in [0, 63]. (The tile loop's node list: a twentieth of an adaptive
// frame at 1024 compiled for the baseline, a pixel at a time.)
uint64_t weighingPlaneBits(const int32_t* i0, const float* t, size_t stride, size_t n);
// `maps` functions bilinear in (u, v) along one stretch of a row: d[i][x]
// = a0[i] + u[x] da[i] + v[x] (db[i] + u[x] dd[i]) for i < maps, x < n
// (adaptive's term weights, u = t_h and v = t_d). In vectors, a stretch's
// last pixels in one masked vector: compiled for the baseline in the tile
// loop they were a tenth of an adaptive frame at 512; a call per map and
// stretch, with a scalar tail, had cost about twice the vectors' work.
void bilinearRows(float* const* d, size_t maps, const float* u, const float* v, size_t n, const float* a0,
  const float* da, const float* db, const float* dd);
// d[x] += w[x] * sum_{i < kh, j < kw} k[i kw + j] rows[i][x + j] for x < n:
// a 2D correlation of one kernel with kh source rows, weighted per output
// pixel (adaptive's spatial tiles). Each rows[i] must hold n + kw - 1 values.
void weightedCorrelateAdd(float* d, const float* w, const float* k, int kw, int kh, const float* const* rows, size_t n);
// Three colour planes turned by the 3 x 3 matrix m (row-major), a block of
// `rows` rows of n pixels at a time: src[3 r + c] is row r of colour plane
// c, and row r of axis j is written at dst[j] + r dstStride: dst_j[i] =
// m[3 j] src_0[i] + m[3 j + 1] src_1[i] + m[3 j + 2] src_2[i] for i < n,
// then +0 up to padTo (>= n: a transform's zero padding). lo[j], hi[j] are
// lowered and raised to the least and greatest value written on axis j
// (adaptive's colour axes).
void turnColors3(const float* const* src, size_t rows, const float* m, float* const* dst, size_t dstStride, size_t n,
  size_t padTo, float* lo, float* hi);
// The same turn clamped at 0 (v > 0 ? v : 0, v as turnColors3 makes it on
// the same path), without the ranges or padding: the way back from the axes,
// straight into the output rows (a clamping pass after it read every row
// again).
void turnColors3Clamped(
  const float* const* src, size_t rows, const float* m, float* const* dst, size_t dstStride, size_t n);
// Along a row of n pixels whose depth weights (i0, t) lie `stride` 32-bit
// words apart (an array of structs, as weighingPlaneBits reads them): d[i] =
// f[i] times node idx's factor at pixel i (1 - t for node i0, t for i0 + 1,
// else 0), bit for bit as a pixel at a time; whether any d[i] is not 0 (the
// exact tiles' group weights: col_h(x) depth_d(x, y)).
bool factorRow(float* d, const float* f, const int32_t* i0, const float* t, size_t stride, size_t n, int32_t idx);
// The same row's weights split into i0Out[i] and tOut[i] (arrays of their
// own, for the loops in vectors after it), lo and hi lowered and raised to
// the least and greatest t, and whether every i0 is i0[0] (the row lies in
// one depth cell). No t may be NaN (the depths are checked before). lo and
// hi may both be null: no range (the term weights need none, and its
// reduction is per call).
bool splitWeights(const int32_t* i0, const float* t, size_t stride, size_t n, int32_t* i0Out, float* tOut, float* lo,
  float* hi);
// Over `rows` rows of n pixels' depth weights (pixel i of row r at i0[r
// rowStride + i stride], t likewise): whether every i0 is i0[0] (the block
// lies in one depth cell), and then lo and hi lowered and raised to the
// least and greatest t (left as they are where it does not). No t may be
// NaN. A box's depth range (tileRanges): a row at a time through
// splitWeights, each call's own reduction had cost about as much as its
// row.
bool blockDepthRange(const int32_t* i0, const float* t, size_t stride, size_t rowStride, size_t rows, size_t n,
  float* lo, float* hi);
// lo[k] and hi[k] lowered and raised to the least and greatest value in
// columns [k cell, (k + 1) cell) of nrows rows of n values (row r at rows + r
// stride), for every k < ceil(n / cell); NaN values are passed over. The
// colours' ranges per cell of adaptive's bound: in the baseline build, a
// running minimum and maximum per column in memory took 0.8 ms a frame
// at 1024 x 1024 on one thread, beside 28 ms for the convolution.
void cellRanges(const float* rows, size_t stride, size_t nrows, size_t n, size_t cell, float* lo, float* hi);
// A row of n pixels' depth weights: pixel i's depth d[i] (metres) on the
// depth axis (1 / d, 0 at infinity, with `vergence`; else d) between the
// `count` ascending nodes, as the engine's axisWeight gives it: i0[i * stride]
// and t[i * stride] (an array of structs), bit for bit. planeBits gains
// 1 << (i0 & 63), and 2 << (i0 & 63) where t > 0; clamped gains the pixels
// beyond the first or last node (for one node: off it, NaN included). (A
// pixel at a time in double, the frame's weights took 3 ns a pixel: a tenth
// of an adaptive frame at 1024 x 1024 in the engine.)
void depthWeightsRow(const float* d, size_t n, const double* nodes, int count, bool vergence, int32_t* i0, float* t,
  size_t stride, uint64_t* planeBits, size_t* clamped);
// Adds a block's colour moments to m[9]: the sums of a, b, c, then of aa,
// ab, ac, bb, bc, cc over the block's pixels, where rows[3 r + k] is row r
// (n pixels) of colour plane k (adaptive's principal axes). Each row is
// summed in float, then added in double.
void colorMoments3(const float* const* rows, size_t nrows, size_t n, double* m);
} // namespace lenssim
