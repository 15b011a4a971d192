#include "ImageFile.h"
#include "LensError.h"
#include "TestLenses.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace lenssim;
namespace fs = std::filesystem;

TEST(ImageFile, ExrRoundTripIsExactFloatZip)
{
  test::TempDir dir;
  PlanarImage img(5, 3, 3);
  for (size_t i = 0; i < img.data.size(); ++i)
    img.data[i] = 1e-7f * static_cast<float>(i * i) + 0.123456789f;
  const std::string path = dir.str("a.exr");
  writeImageFile(path, img, { "R", "G", "B" }, { { "Software", "lenssim-test" } });
  ImageFileInfo info;
  PlanarImage back = readImageFile(path, &info);
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.height, 3);
  EXPECT_EQ(back.channels, 3);
  EXPECT_EQ(back.data, img.data);
  EXPECT_TRUE(info.isFloat);
  EXPECT_EQ(info.bitsPerSample, 32);
  auto in = OIIO::ImageInput::open(path);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().get_string_attribute("compression"), "zip");
  EXPECT_EQ(in->spec().get_string_attribute("Software"), "lenssim-test");
  // Only the final file remains: the temporary was renamed.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(ImageFile, RowZeroIsTheTopOfThePicture)
{
  test::TempDir dir;
  // An 8-bit PNG written by OpenImageIO directly, top row bright.
  const std::string path = dir.str("top.png");
  {
    auto out = OIIO::ImageOutput::create(path);
    OIIO::ImageSpec spec(2, 2, 1, OIIO::TypeDesc::UINT8);
    ASSERT_TRUE(out->open(path, spec));
    const unsigned char px[4] = { 255, 128, 0, 0 };
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px));
    out->close();
  }
  ImageFileInfo info;
  PlanarImage img = readImageFile(path, &info);
  EXPECT_FLOAT_EQ(img.at(0, 0, 0), 1.0f);
  // Integer samples are read as their plain value / 255, no colour decoding.
  EXPECT_FLOAT_EQ(img.at(0, 0, 1), 128.0f / 255.0f);
  EXPECT_FLOAT_EQ(img.at(0, 1, 0), 0.0f);
  EXPECT_FALSE(info.isFloat);
  EXPECT_EQ(info.bitsPerSample, 8);
}

TEST(ImageFile, ErrorsNameTheFile)
{
  test::TempDir dir;
  const std::string missing = dir.str("nope.exr");
  try
  {
    readImageFile(missing);
    FAIL();
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("not found"), std::string::npos);
  }
  const std::string garbage = dir.str("garbage.exr");
  std::ofstream(garbage) << "this is not an image";
  try
  {
    readImageFile(garbage);
    FAIL();
  }
  catch (const LensError& e)
  {
    EXPECT_NE(std::string(e.what()).find(garbage), std::string::npos) << e.what();
  }
  // A truncated EXR: the header survives, the pixels do not.
  PlanarImage img(64, 64, 1);
  for (size_t i = 0; i < img.data.size(); ++i)
    img.data[i] = static_cast<float>(i % 17);
  const std::string good = dir.str("good.exr");
  writeImageFile(good, img, { "Y" });
  const auto size = fs::file_size(good);
  fs::resize_file(good, size / 2);
  EXPECT_THROW(readImageFile(good), LensError);
  EXPECT_THROW(readImageFile(dir.str()), LensError); // a folder
}
