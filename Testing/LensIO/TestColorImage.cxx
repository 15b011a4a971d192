// sRGB encoding of 8-bit outputs: the table gives exactly what the formula
// gives, on dense samples and on both sides of every code's threshold; a
// PNG written from the codes directly is the file the encoded floats make.
#include "ColorImage.h"

#include "TestLenses.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <random>

using namespace lenssim;

namespace
{
float byFormula(float v)
{
  return static_cast<float>(std::round(linearToSrgb(v) * 255.0) / 255.0);
}
} // namespace

TEST(ColorImage, EightBitEncodingEqualsTheFormula)
{
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.1f, 1.1f);
  for (int i = 0; i < 2000000; ++i)
  {
    const float v = u(rng);
    ASSERT_EQ(encodeSrgb8(v), byFormula(v)) << v;
  }
  // Every float between 0 and 1 whose code differs from the previous
  // float's: walk the codes' boundaries by the formula and check the floats
  // next to each.
  for (int k = 1; k < 256; ++k)
  {
    const double x = srgbToLinear((k - 0.5) / 255.0);
    float f = static_cast<float>(x);
    for (int step = 0; step < 64; ++step)
      f = std::nextafter(f, -1.0f);
    for (int step = 0; step < 128; ++step, f = std::nextafter(f, 2.0f))
      ASSERT_EQ(encodeSrgb8(f), byFormula(f)) << "code " << k << " at " << f;
  }
  EXPECT_EQ(encodeSrgb8(NAN), 0.0f);
  EXPECT_EQ(encodeSrgb8(-1.0f), 0.0f);
  EXPECT_EQ(encodeSrgb8(7.0f), 1.0f);
  EXPECT_EQ(encodeSrgb8(1.0f), 1.0f);
  // The bulk encoder (what writing a PNG uses) gives the same codes as the
  // one above, at the boundaries, the ends and NaN too.
  std::vector<float> many{ NAN, -1.0f, 0.0f, -0.0f, 1.0f, 7.0f, INFINITY, -INFINITY, 1e-30f };
  for (int k = 1; k < 256; ++k)
  {
    const float f = static_cast<float>(srgbToLinear((k - 0.5) / 255.0));
    many.insert(many.end(), { std::nextafter(f, -1.0f), f, std::nextafter(f, 2.0f) });
  }
  for (int i = 0; i < 100000; ++i)
    many.push_back(u(rng));
  std::vector<float> bulk = many;
  encodeSrgb8InPlace(bulk.data(), bulk.size());
  std::vector<uint8_t> codes(many.size());
  encodeSrgb8Codes(many.data(), many.size(), codes.data());
  for (size_t i = 0; i < many.size(); ++i)
  {
    ASSERT_EQ(bulk[i], encodeSrgb8(many[i])) << many[i];
    ASSERT_EQ(codes[i], std::lround(encodeSrgb8(many[i]) * 255.0)) << many[i];
  }
}

TEST(ColorImage, EightBitDecodingEqualsTheFormula)
{
  test::TempDir dir;
  PlanarImage codes(256, 1, 3);
  for (int k = 0; k < 256; ++k)
    for (int c = 0; c < 3; ++c)
      codes.at(c, 0, k) = static_cast<float>(k) / 255.0f;
  writeImageFile(dir.str("codes.png"), codes, { "R", "G", "B" });
  ColorImageInfo info;
  const PlanarImage lin = readColorImage(dir.str("codes.png"), &info);
  const PlanarImage raw = readImageFile(dir.str("codes.png")); // OpenImageIO's values, 0 to 1
  EXPECT_TRUE(info.srgb);
  for (int k = 0; k < 256; ++k)
    ASSERT_EQ(lin.at(1, 0, k), static_cast<float>(srgbToLinear(raw.at(1, 0, k)))) << k;
  // Round trip: encoding the decoded codes gives the codes back.
  for (int k = 0; k < 256; ++k)
    ASSERT_EQ(encodeSrgb8(lin.at(0, 0, k)), static_cast<float>(k / 255.0)) << k;
}

// The in-place decoder (8-bit frame buffers, files) takes a pow per code, not
// per sample: whatever the samples, it gives the formula's value bit for bit.
namespace
{
void expectTheFormula(const std::vector<float>& v)
{
  std::vector<float> decoded = v;
  decodeSrgbInPlace(decoded.data(), decoded.size());
  for (size_t i = 0; i < v.size(); ++i)
  {
    const float expected = static_cast<float>(srgbToLinear(v[i]));
    if (std::isnan(expected))
    {
      ASSERT_TRUE(std::isnan(decoded[i])) << v[i];
    }
    else
    {
      ASSERT_EQ(std::memcmp(&decoded[i], &expected, sizeof(float)), 0)
        << v[i] << " (sign " << std::signbit(v[i]) << ") -> " << decoded[i] << ", formula " << expected;
    }
  }
}
} // namespace

TEST(ColorImage, InPlaceDecodingEqualsTheFormulaOnAnySamples)
{
  std::mt19937 rng(5);
  std::vector<float> v;
  for (int k = 0; k < 256; ++k) // 8-bit codes, as a float k / 255 and as k * (1 / 255)
  {
    v.push_back(static_cast<float>(k) / 255.0f);
    v.push_back(static_cast<float>(k * (1.0 / 255.0)));
  }
  for (int k = 0; k < 65536; k += 7) // 16-bit values share codes' keys without being their values
    v.push_back(static_cast<float>(k) / 65535.0f);
  std::uniform_real_distribution<float> u(-0.1f, 1.2f);
  for (int i = 0; i < 20000; ++i)
    v.push_back(u(rng));
  for (float s : { 0.0f, -0.0f, 1.0f, 1.0f + 1e-7f, 1e-30f, -2e-3f, 300.0f, INFINITY, -INFINITY, NAN })
    v.push_back(s);
  // Both ends of the codes' range: around -0.5 / 255 and 255.5 / 255 (a key
  // out of 0 to 255 would index out of the table).
  for (float edge : { -0.5f / 255.0f, 255.5f / 255.0f })
  {
    float x = edge;
    for (int k = 0; k < 8; ++k)
      x = std::nextafter(x, -INFINITY);
    for (int k = 0; k < 16; ++k, x = std::nextafter(x, INFINITY))
      v.push_back(x);
  }
  std::shuffle(v.begin(), v.end(), rng);
  expectTheFormula(v);
  // Which sample of a code comes first decides what is kept: both orders of
  // the zeros, and a code's value before and after a neighbour of it.
  const float c = 128 / 255.0f, n = std::nextafter(c, 1.0f);
  for (const std::vector<float>& order :
    { std::vector<float>{ 0.0f, -0.0f }, { -0.0f, 0.0f }, { c, n, c }, { n, c, n } })
    expectTheFormula(order);
}

TEST(ColorImage, EightBitPngsHoldTheEncodedCodes)
{
  // writeColorImage puts the codes straight into the PNG: the very file
  // that quantising the encoded floats writes, for 1, 3 and 4 channels, on
  // samples across and outside [0, 1] (NaN too).
  test::TempDir dir;
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> u(-0.1f, 1.1f);
  for (int channels : { 1, 3, 4 })
  {
    PlanarImage linear(37, 11, channels);
    for (float& v : linear.data)
      v = u(rng);
    linear.data[5] = std::nanf("");
    linear.data[6] = INFINITY;
    const std::map<std::string, std::string> md = { { "Software", "lenssim test" } };
    const std::string direct = dir.str("direct" + std::to_string(channels) + ".png");
    writeColorImage(direct, linear, md);
    PlanarImage enc = linear;
    encodeSrgb8InPlace(enc.data.data(), enc.data.size());
    std::map<std::string, std::string> encMd = md;
    encMd["oiio:ColorSpace"] = "sRGB";
    const std::string viaFloats = dir.str("floats" + std::to_string(channels) + ".png");
    writeImageFile(viaFloats, enc, {}, encMd);
    std::ifstream a(direct, std::ios::binary), b(viaFloats, std::ios::binary);
    const std::string bytesA((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
    const std::string bytesB((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>());
    EXPECT_GT(bytesA.size(), 100u);
    EXPECT_EQ(bytesA, bytesB) << channels;
  }
}
