// PNG and OpenEXR through libpng and OpenEXR directly (ImageFormats.h),
// against OpenImageIO as the independent reference: every such file the
// project ships reads the same (sizes, channel order and names, every
// sample's bits), files written directly read back in OpenImageIO as
// written (samples, names, attributes, compression), and the other formats
// still go through OpenImageIO's module.
#include "ImageFormats.h"

#include "ImageFile.h"
#include "LensError.h"
#include "LibpngReference.h"
#include "TestLenses.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

using namespace lenssim;
namespace fs = std::filesystem;

namespace
{
// OpenImageIO's reading, planar; unassociated alpha (as stored, as the
// direct reader keeps it).
PlanarImage readWithOIIO(const std::string& path, std::vector<std::string>* names = nullptr)
{
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(path, &config);
  if (!in)
    throw std::runtime_error(path + ": " + OIIO::geterror());
  const OIIO::ImageSpec& s = in->spec();
  std::vector<float> px(static_cast<size_t>(s.width) * s.height * s.nchannels);
  if (!in->read_image(0, 0, 0, s.nchannels, OIIO::TypeDesc::FLOAT, px.data()))
    throw std::runtime_error(path + ": " + in->geterror());
  PlanarImage img(s.width, s.height, s.nchannels);
  for (int c = 0; c < s.nchannels; ++c)
    for (size_t i = 0; i < img.planeSize(); ++i)
      img.channel(c)[i] = px[i * s.nchannels + c];
  if (names)
    *names = s.channelnames;
  return img;
}

std::vector<std::string> shippedImages(const std::string& ext)
{
  std::vector<std::string> files;
  for (const char* root : { LENSSIM_SOURCE_DIR "/Data", LENSSIM_SOURCE_DIR "/Testing/Data" })
    for (const auto& e : fs::recursive_directory_iterator(root))
      if (e.is_regular_file() && e.path().extension() == ext && e.path().string().find("Bad") == std::string::npos)
        files.push_back(e.path().string());
  return files;
}

void expectSameAsOIIO(const std::string& path)
{
  ImageFileInfo info;
  const PlanarImage direct = readImageFile(path, &info);
  std::vector<std::string> names;
  const PlanarImage ref = readWithOIIO(path, &names);
  ASSERT_EQ(direct.width, ref.width) << path;
  ASSERT_EQ(direct.height, ref.height) << path;
  ASSERT_EQ(direct.channels, ref.channels) << path;
  if (imageFormatOfFile(path) == ImageFormat::OpenEXR)
    EXPECT_EQ(info.channelNames, names) << path;
  // Bit for bit (NaN where both are NaN).
  for (size_t i = 0; i < direct.data.size(); ++i)
    if (!(std::isnan(direct.data[i]) && std::isnan(ref.data[i])))
      ASSERT_EQ(direct.data[i], ref.data[i]) << path << " sample " << i;
}
} // namespace

TEST(ImageFormats, EveryShippedPngAndExrReadsAsOpenImageIOReadsIt)
{
  const auto png = shippedImages(".png"), exr = shippedImages(".exr");
  EXPECT_GT(png.size(), 10u);
  EXPECT_GT(exr.size(), 10u);
  for (const auto& f : png)
    expectSameAsOIIO(f);
  for (const auto& f : exr)
    expectSameAsOIIO(f);
}

TEST(ImageFormats, PngKindsReadAsStored)
{
  test::TempDir dir;
  std::mt19937 rng(5);
  // Grey, grey + alpha, RGB and RGBA at 8 and 16 bits, written by OpenImageIO.
  for (int channels : { 1, 2, 3, 4 })
    for (OIIO::TypeDesc type : { OIIO::TypeDesc::UINT8, OIIO::TypeDesc::UINT16 })
    {
      const std::string path = dir.str("k" + std::to_string(channels) + "_" + std::to_string(type.size()) + ".png");
      OIIO::ImageSpec spec(7, 5, channels, type);
      spec.attribute("oiio:UnassociatedAlpha", 1);
      std::vector<float> px(static_cast<size_t>(7 * 5 * channels));
      for (float& v : px)
        v = std::uniform_int_distribution<int>(0, 255)(rng) / 255.0f;
      auto out = OIIO::ImageOutput::create(path);
      ASSERT_TRUE(out && out->open(path, spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) && out->close());
      expectSameAsOIIO(path);
      ImageFileInfo info;
      readImageFile(path, &info);
      EXPECT_EQ(info.bitsPerSample, static_cast<int>(type.size() * 8)) << path;
      EXPECT_FALSE(info.isFloat);
      EXPECT_EQ(info.format, "png");
    }
}

TEST(ImageFormats, PngKindsLeftToLibpngReadAsOpenImageIOReadsThem)
{
  // The kinds lenssim's own PNG reader leaves to libpng (PngCodec.h):
  // palettes, grey below 8 bits, interlacing, a transparent colour.
  test::TempDir dir;
  unsigned seed = 6;
  auto samples = [&](size_t n, int range) { return test::randomBytes(n, ++seed, range); };
  png_color_16 key{};
  key.red = 3;
  key.green = 7;
  test::Bytes keyed = samples(9 * 4 * 3, 8);
  keyed[0] = 3, keyed[1] = 7, keyed[2] = 0; // the first pixel has the transparent colour
  const std::vector<std::pair<std::string, test::Bytes>> files = {
    { "palette.png", test::encodeWithLibpng(samples(9 * 4, 16), 9, 4, 8, PNG_COLOR_TYPE_PALETTE, PNG_FILTER_NONE) },
    { "grey4.png", test::encodeWithLibpng(samples(5 * 4, 256), 9, 4, 4, PNG_COLOR_TYPE_GRAY, PNG_FILTER_SUB) },
    { "adam7.png", test::encodeWithLibpng(samples(9 * 4 * 3, 256), 9, 4, 8, PNG_COLOR_TYPE_RGB, PNG_ALL_FILTERS,
                     PNG_INTERLACE_ADAM7) },
    { "adam7-16.png", test::encodeWithLibpng(samples(9 * 4 * 8, 256), 9, 4, 16, PNG_COLOR_TYPE_RGB_ALPHA,
                        PNG_FILTER_PAETH, PNG_INTERLACE_ADAM7) },
    { "trns.png", test::encodeWithLibpng(keyed, 9, 4, 8, PNG_COLOR_TYPE_RGB, PNG_FILTER_UP,
                    PNG_INTERLACE_NONE, 8192, {}, &key) },
  };
  for (const auto& [name, bytes] : files)
  {
    ASSERT_FALSE(bytes.empty()) << name;
    std::ofstream(dir.str(name), std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    expectSameAsOIIO(dir.str(name));
  }
  // The transparent colour became alpha: 0 where a pixel has it, else 1.
  const PlanarImage t = readImageFile(dir.str("trns.png"));
  ASSERT_EQ(t.channels, 4);
  for (size_t i = 0; i < t.planeSize(); ++i)
  {
    const bool transparent = keyed[3 * i] == 3 && keyed[3 * i + 1] == 7 && keyed[3 * i + 2] == 0;
    EXPECT_EQ(t.channel(3)[i], transparent ? 0.0f : 1.0f) << i;
  }
  EXPECT_EQ(t.channel(3)[0], 0.0f);
}

TEST(ImageFormats, WrittenFilesReadBackInOpenImageIO)
{
  test::TempDir dir;
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-0.2f, 1.2f);
  PlanarImage img(33, 17, 3);
  for (float& v : img.data)
    v = u(rng);
  const std::map<std::string, std::string> attrs = { { "Software", "lenssim-test" },
    { "lenssim:command_line", "lenssim apply --x" } };
  // PNG: 8-bit, each sample clamped and rounded as OpenImageIO quantises.
  writeImageFile(dir.str("a.png"), img, { "R", "G", "B" }, attrs);
  const PlanarImage png = readWithOIIO(dir.str("a.png"));
  for (size_t i = 0; i < img.data.size(); ++i)
  {
    const float q = std::floor(std::clamp(img.data[i], 0.0f, 1.0f) * 255.0f + 0.5f) / 255.0f;
    ASSERT_NEAR(png.data[i], q, 1e-7f) << i;
  }
  {
    auto in = OIIO::ImageInput::open(dir.str("a.png"));
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().get_string_attribute("Software"), "lenssim-test");
    EXPECT_EQ(in->spec().get_string_attribute("lenssim:command_line"), "lenssim apply --x");
  }
  // OpenEXR: float32, named channels, attributes, the compression asked for.
  for (const char* compression : { "", "none", "zips", "piz", "dwaa" })
  {
    std::map<std::string, std::string> a = attrs;
    if (*compression)
      a["compression"] = compression;
    const std::string path = dir.str(std::string("b") + compression + ".exr");
    writeImageFile(path, img, { "R", "G", "B" }, a);
    std::vector<std::string> names;
    const PlanarImage exr = readWithOIIO(path, &names);
    EXPECT_EQ(names, (std::vector<std::string>{ "R", "G", "B" }));
    if (std::string(compression) != "dwaa") // lossy
      EXPECT_EQ(exr.data, img.data) << compression;
    auto in = OIIO::ImageInput::open(path);
    ASSERT_TRUE(in);
    EXPECT_EQ(in->spec().get_string_attribute("compression"), *compression ? compression : "zip");
    EXPECT_EQ(in->spec().get_string_attribute("lenssim:command_line"), "lenssim apply --x");
    EXPECT_EQ(in->spec().get_string_attribute("DateTime"), ""); // no time stamp: same input, same bytes
  }
  // Unnamed channels are named as OpenImageIO names them.
  PlanarImage one(4, 4, 1);
  writeImageFile(dir.str("y.exr"), one, {});
  std::vector<std::string> names;
  readWithOIIO(dir.str("y.exr"), &names);
  EXPECT_EQ(names, (std::vector<std::string>{ "Y" }));
  EXPECT_THROW(writeImageFile(dir.str("c.exr"), img, {}, { { "compression", "lzma" } }), LensError);
}

TEST(ImageFormats, ExrChannelsComeInOpenImageIOsOrder)
{
  test::TempDir dir;
  // A file's channels are stored sorted by name; OpenImageIO gives R G B A
  // first, then the rest.
  PlanarImage img(3, 2, 5);
  for (int c = 0; c < 5; ++c)
    std::fill(img.channel(c), img.channel(c) + img.planeSize(), static_cast<float>(c));
  const std::string path = dir.str("order.exr");
  writeImageFile(path, img, { "Z", "A", "B", "G", "R" });
  ImageFileInfo info;
  const PlanarImage back = readImageFile(path, &info);
  EXPECT_EQ(info.channelNames, (std::vector<std::string>{ "R", "G", "B", "A", "Z" }));
  EXPECT_EQ(info.alphaChannel, 3);
  EXPECT_EQ(back.at(0, 0, 0), 4.0f); // R was written as channel 4
  expectSameAsOIIO(path);
}

TEST(ImageFormats, OtherFormatsGoThroughOpenImageIOsModule)
{
  test::TempDir dir;
  PlanarImage img(6, 4, 3);
  for (size_t i = 0; i < img.data.size(); ++i)
    img.data[i] = 0.01f * static_cast<float>(i);
  writeImageFile(dir.str("a.tif"), img, { "R", "G", "B" });
  ImageFileInfo info;
  const PlanarImage back = readImageFile(dir.str("a.tif"), &info);
  EXPECT_EQ(info.format, "tiff");
  EXPECT_EQ(back.data, img.data);
  EXPECT_EQ(imageFormatOfFile(dir.str("a.tif")), ImageFormat::Other);
}

TEST(ImageFormats, DamagedFilesAreErrorsNamingTheFile)
{
  test::TempDir dir;
  PlanarImage img(64, 64, 3);
  writeImageFile(dir.str("ok.png"), img, {});
  writeImageFile(dir.str("ok.exr"), img, {});
  for (const char* name : { "ok.png", "ok.exr" })
  {
    // Truncated at several places: the header, the pixels.
    std::ifstream f(dir.str(name), std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    for (size_t keep : { size_t(10), size_t(40), bytes.size() / 2, bytes.size() - 5 })
    {
      const std::string cut = dir.str(std::string("cut-") + std::to_string(keep) + name);
      std::ofstream(cut, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(keep));
      try
      {
        readImageFile(cut);
        ADD_FAILURE() << cut << " read";
      }
      catch (const LensError& e)
      {
        EXPECT_NE(std::string(e.what()).find(cut), std::string::npos) << e.what();
      }
    }
  }
  // A header attribute whose size runs past the end: named at once, with
  // the attribute (OpenEXR would first allocate and fill what it states,
  // here 1.9 GB).
  {
    std::ifstream in(dir.str("ok.exr"), std::ios::binary);
    std::string b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t nameEnd = b.find('\0', 8), typeEnd = b.find('\0', nameEnd + 1);
    const int32_t stated = 0x73736513;
    std::memcpy(&b[typeEnd + 1], &stated, 4);
    const std::string huge = dir.str("huge-attribute.exr");
    std::ofstream(huge, std::ios::binary).write(b.data(), static_cast<std::streamsize>(b.size()));
    try
    {
      readImageFile(huge);
      ADD_FAILURE() << huge << " read";
    }
    catch (const LensError& e)
    {
      const std::string what = e.what();
      EXPECT_NE(what.find(huge), std::string::npos) << what;
      EXPECT_NE(what.find("'" + b.substr(8, nameEnd - 8) + "'"), std::string::npos) << what;
      EXPECT_NE(what.find(std::to_string(stated)), std::string::npos) << what;
    }
  }
  // A zip block's checksum changed: lenssim's reader declines it, OpenEXR
  // then names the damage.
  std::ifstream f(dir.str("ok.exr"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  bytes[bytes.size() - 2] ^= 0x5a; // the last block's Adler-32
  const std::string bad = dir.str("bad.exr");
  std::ofstream(bad, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  try
  {
    readImageFile(bad);
    ADD_FAILURE() << bad << " read";
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
}
