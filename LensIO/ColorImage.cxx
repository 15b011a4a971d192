#include "ColorImage.h"

#include "ImageFormats.h"
#include "LensError.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <vector>

namespace lenssim
{
double srgbToLinear(double v)
{
  return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

double linearToSrgb(double v)
{
  v = std::clamp(v, 0.0, 1.0);
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

const std::array<float, 256>& srgb8ToLinear()
{
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (int k = 0; k < 256; ++k)
      t[static_cast<size_t>(k)] = static_cast<float>(srgbToLinear(k / 255.0));
    return t;
  }();
  return table;
}

void decodeSrgbInPlace(float* p, size_t n)
{
  // 8-bit data hold 256 values: each is decoded once, the first time it
  // appears (keyed by its code); a sample that is not that code's value
  // (16-bit files, computed images) takes the formula. Exact either way.
  // Keys compare as bits: -0 is not 0 (the formula keeps the sign).
  constexpr uint32_t kNone = 0xFFFFFFFFu; // a NaN's bits: never a key
  std::array<uint32_t, 256> code;
  std::array<float, 256> linear{};
  code.fill(kNone);
  for (size_t j = 0; j < n; ++j)
  {
    float& v = p[j];
    // The key: the nearest code (any mapping would do, the bits decide),
    // inside (-0.5, 255.5) so that it is 0 to 255.
    const float scaled = v * 255.0f + 0.5f;
    if (!(scaled > 0.0f && scaled < 256.0f)) // NaN too
    {
      v = static_cast<float>(srgbToLinear(v));
      continue;
    }
    const size_t i = static_cast<size_t>(scaled);
    uint32_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    if (code[i] == kNone)
    {
      code[i] = bits;
      linear[i] = static_cast<float>(srgbToLinear(v));
    }
    v = code[i] == bits ? linear[i] : static_cast<float>(srgbToLinear(v));
  }
}

// The 8-bit sRGB code of a linear value, round(255 srgb(v)), without a pow
// per sample: that code is monotonic in v, so it is the number of the 255
// thresholds at or below v, each the smallest float that reaches its code
// (found once by bisection on the floats with the same formula, so every
// input gets exactly the code the formula gives). Writing a 1024 x 1024 PNG
// spent most of its time in pow before, then in a binary search over the
// thresholds (12% of a 30-frame apply): now the float's top bits pick a
// bucket whose first code a table holds, and the thresholds inside the
// bucket (none or one: a bucket spans 0.2% of its value, codes at least 0.9%)
// step it up.
namespace
{
struct EncodeTables
{
  std::array<float, 257> threshold{}; // [k]: smallest float with code >= k; [256] = inf
  std::vector<uint8_t> bucketCode;    // code at the start of each bucket of floats in [0, 1]
};

const EncodeTables& encodeTables()
{
  using Tables = EncodeTables;
  static const Tables T = [] {
    Tables t;
    auto code = [](float x) { return static_cast<int>(std::round(linearToSrgb(x) * 255.0)); };
    t.threshold[0] = -INFINITY;
    t.threshold[256] = INFINITY;
    for (int k = 1; k < 256; ++k)
    {
      // Floats in [0, 1] are ordered as their bit patterns.
      uint32_t lo = 0, hi = 0x3f800000u; // 0.0f, 1.0f; code(1) = 255 >= k
      while (lo < hi)
      {
        const uint32_t mid = lo + (hi - lo) / 2;
        float x;
        std::memcpy(&x, &mid, sizeof x);
        if (code(x) >= k)
          hi = mid;
        else
          lo = mid + 1;
      }
      std::memcpy(&t.threshold[static_cast<size_t>(k)], &lo, sizeof(float));
    }
    t.bucketCode.resize((0x3f800000u >> 14) + 1);
    for (uint32_t b = 0; b < t.bucketCode.size(); ++b)
    {
      const uint32_t bits = b << 14;
      float x;
      std::memcpy(&x, &bits, sizeof x);
      t.bucketCode[b] = static_cast<uint8_t>(
        std::upper_bound(t.threshold.begin() + 1, t.threshold.begin() + 256, x) - t.threshold.begin() - 1);
    }
    return t;
  }();
  return T;
}

inline int encodeCode(const EncodeTables& T, float v)
{
  if (!(v > 0.0f))
    return 0; // negative, zero and NaN: code 0, as the formula clamps
  if (v >= 1.0f)
    return 255;
  uint32_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  int k = T.bucketCode[bits >> 14];
  while (v >= T.threshold[static_cast<size_t>(k) + 1])
    ++k;
  return k;
}
} // namespace

float encodeSrgb8(float v)
{
  return static_cast<float>(encodeCode(encodeTables(), v) / 255.0);
}

void encodeSrgb8InPlace(float* p, size_t n)
{
  // The tables looked up once, the code inline: a call per sample was 6% of
  // a 30-frame apply (a PNG per frame).
  const EncodeTables& T = encodeTables();
  std::array<float, 256> value;
  for (int k = 0; k < 256; ++k)
    value[static_cast<size_t>(k)] = static_cast<float>(k / 255.0);
  for (size_t i = 0; i < n; ++i)
    p[i] = value[static_cast<size_t>(encodeCode(T, p[i]))];
}

void encodeSrgb8Codes(const float* v, size_t n, uint8_t* codes)
{
  const EncodeTables& T = encodeTables();
  for (size_t i = 0; i < n; ++i)
    codes[i] = static_cast<uint8_t>(encodeCode(T, v[i]));
}

bool isLinearFloatFormat(const std::string& path)
{
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".exr" || ext == ".tif" || ext == ".tiff" || ext == ".hdr" || ext == ".fits";
}

PlanarImage readColorImage(const std::string& path, ColorImageInfo* info)
{
  // What decodeSrgbInPlace makes of an 8-bit sample as read (code / 255 in
  // float), applied by the reader as it widens the codes: the same bits
  // without a second pass over the image (Benchmarks.md, "OpenEXR through
  // libdeflate, and colour codes straight through").
  static const std::array<float, 256> kDecoded8 = [] {
    std::array<float, 256> t{};
    for (int k = 0; k < 256; ++k)
      t[static_cast<size_t>(k)] = static_cast<float>(srgbToLinear(static_cast<float>(k) * (1.0f / 255.0f)));
    return t;
  }();
  ImageFileInfo fi;
  PlanarImage img = readImageFile(path, &fi, kDecoded8);
  ColorImageInfo ci;
  ci.fileChannels = img.channels;
  ci.bitsPerSample = fi.bitsPerSample;
  int keep = img.channels;
  if (img.channels == 2 || img.channels == 4)
  {
    keep = img.channels - 1;
    ci.alphaDropped = true;
  }
  else if (img.channels > 4)
  {
    throw LensError(path + ": " + std::to_string(img.channels) +
      " channels; a colour image has 1 (grey), 3 (RGB) or 4 (RGBA)");
  }
  PlanarImage out;
  if (keep == img.channels)
    out = std::move(img);
  else
  {
    out = PlanarImage(img.width, img.height, keep);
    std::copy(img.data.begin(), img.data.begin() + out.data.size(), out.data.begin());
  }
  ci.srgb = !fi.isFloat;
  // Integer samples (codes over their range) are finite and non-negative.
  for (const float& v : out.data)
    if (fi.isFloat && (!std::isfinite(v) || v < 0.0f))
    {
      const size_t px = static_cast<size_t>(&v - out.data.data()) % out.planeSize();
      throw LensError(path + ": colour sample at (row " + std::to_string(px / out.width) + ", col " +
        std::to_string(px % out.width) + ") is " + std::to_string(v) +
        "; colour must be finite and non-negative (linear light)");
    }
  if (ci.srgb && !fi.codeValuesApplied)
    decodeSrgbInPlace(out.data.data(), out.data.size());
  if (info)
    *info = ci;
  return out;
}

PlanarImage readDepthImage(const std::string& path)
{
  PlanarImage img = readImageFile(path);
  if (img.channels != 1)
  {
    throw LensError(path + ": a depth map has one channel (metres), found " + std::to_string(img.channels));
  }
  return img;
}

void writeColorImage(const std::string& path, const PlanarImage& linear,
  const std::map<std::string, std::string>& metadata)
{
  const bool floatOut = isLinearFloatFormat(path);
  std::vector<std::string> names;
  if (linear.channels == 1)
    names = { "Y" };
  else if (linear.channels == 3)
    names = { "R", "G", "B" };
  if (floatOut)
  {
    writeImageFile(path, linear, names, metadata);
    return;
  }
  std::map<std::string, std::string> md = metadata;
  md["oiio:ColorSpace"] = "sRGB";
  if (imageFormatOfName(path) == ImageFormat::PNG && linear.channels <= 4 && linear.width > 0 && linear.height > 0)
  {
    // The codes straight into the PNG's samples: no float copy of the
    // image to quantise again (the same bytes: code k's value k / 255
    // quantises back to k).
    const EncodeTables& T = encodeTables();
    const size_t C = static_cast<size_t>(linear.channels), n = linear.planeSize();
    std::unique_ptr<unsigned char[]> samples(new unsigned char[n * C]); // every sample written below
    for (size_t c = 0; c < C; ++c)
    {
      const float* v = linear.channel(static_cast<int>(c));
      unsigned char* out = samples.get() + c;
      for (size_t i = 0; i < n; ++i)
        out[i * C] = static_cast<unsigned char>(encodeCode(T, v[i]));
    }
    writePngSamples(path, samples.get(), linear.width, linear.height, linear.channels, md);
    return;
  }
  PlanarImage enc = linear;
  encodeSrgb8InPlace(enc.data.data(), enc.data.size());
  writeImageFile(path, enc, names, md);
}
} // namespace lenssim
