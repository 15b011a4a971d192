#include "ImageFormats.h"

#include "ExrCodec.h"
#include "LensError.h"
#include "PngCodec.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfPartType.h>
#include <ImfStringAttribute.h>
#include <png.h>

#include <algorithm>
#include <cctype>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace lenssim
{
namespace
{
std::string extensionOf(const std::string& path)
{
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

// --- PNG -------------------------------------------------------------------
// Written by PngCodec.h; read by it where it can, by libpng otherwise.
// libpng reports errors by longjmp: the calls that can fail run in small
// functions holding no C++ objects, each with its own setjmp.
// One PNG being read, and libpng's last error message.
struct PngFile
{
  png_structp png = nullptr;
  png_infop info = nullptr;
  FILE* fp = nullptr;
  char message[256] = "";
};

void pngError(png_structp png, png_const_charp msg)
{
  auto* r = static_cast<PngFile*>(png_get_error_ptr(png));
  std::snprintf(r->message, sizeof r->message, "%s", msg);
  png_longjmp(png, 1);
}
void pngWarning(png_structp, png_const_charp) {}

// Header and transforms: 8 or 16 bits per sample as stored, palettes and
// transparency expanded, grey below 8 bits widened.
bool pngReadHeader(PngFile& r, png_uint_32& w, png_uint_32& h, int& channels, int& bits)
{
  if (setjmp(png_jmpbuf(r.png)))
    return false;
  png_init_io(r.png, r.fp);
  png_set_sig_bytes(r.png, 8);
  png_set_user_limits(r.png, kMaxImageDimension, kMaxImageDimension);
  png_read_info(r.png, r.info);
  int colorType = 0, interlace = 0;
  png_get_IHDR(r.png, r.info, &w, &h, &bits, &colorType, &interlace, nullptr, nullptr);
  if (colorType == PNG_COLOR_TYPE_PALETTE)
    png_set_palette_to_rgb(r.png);
  if (colorType == PNG_COLOR_TYPE_GRAY && bits < 8)
    png_set_expand_gray_1_2_4_to_8(r.png);
  if (png_get_valid(r.png, r.info, PNG_INFO_tRNS))
    png_set_tRNS_to_alpha(r.png);
  if (bits == 16)
    png_set_swap(r.png); // host order (little-endian)
  if (interlace != PNG_INTERLACE_NONE)
    png_set_interlace_handling(r.png);
  png_read_update_info(r.png, r.info);
  channels = png_get_channels(r.png, r.info);
  bits = png_get_bit_depth(r.png, r.info);
  return true;
}

bool pngReadRows(PngFile& r, png_bytepp rows)
{
  if (setjmp(png_jmpbuf(r.png)))
    return false;
  png_read_image(r.png, rows);
  png_read_end(r.png, nullptr);
  return true;
}

// Channel names as OpenImageIO gives unnamed channels.
std::vector<std::string> defaultChannelNames(int n)
{
  if (n == 1)
    return { "Y" };
  std::vector<std::string> names;
  const char* rgba[] = { "R", "G", "B", "A" };
  for (int c = 0; c < n; ++c)
    names.push_back(c < 4 ? rgba[c] : "channel" + std::to_string(c));
  return names;
}

// R, G, B, A (or Red, Green, Blue, Alpha, any case) before other channels of
// the same layer, as OpenImageIO orders an OpenEXR file's channels.
int channelRank(const std::string& name)
{
  const size_t dot = name.rfind('.');
  std::string base = dot == std::string::npos ? name : name.substr(dot + 1);
  std::transform(base.begin(), base.end(), base.begin(), [](unsigned char c) { return std::tolower(c); });
  if (base == "r" || base == "red")
    return 0;
  if (base == "g" || base == "green")
    return 1;
  if (base == "b" || base == "blue")
    return 2;
  if (base == "a" || base == "alpha")
    return 3;
  return 4;
}
std::string layerOf(const std::string& name)
{
  const size_t dot = name.rfind('.');
  return dot == std::string::npos ? std::string() : name.substr(0, dot);
}
} // namespace

ImageFormat imageFormatOfFile(const std::string& path)
{
  std::ifstream f(path, std::ios::binary);
  unsigned char sig[8] = {};
  f.read(reinterpret_cast<char*>(sig), 8);
  if (f.gcount() == 8 && png_sig_cmp(sig, 0, 8) == 0)
    return ImageFormat::PNG;
  if (f.gcount() >= 4 && sig[0] == 0x76 && sig[1] == 0x2f && sig[2] == 0x31 && sig[3] == 0x01)
    return ImageFormat::OpenEXR;
  return ImageFormat::Other;
}

ImageFormat imageFormatOfName(const std::string& path)
{
  const std::string e = extensionOf(path);
  if (e == ".png")
    return ImageFormat::PNG;
  if (e == ".exr")
    return ImageFormat::OpenEXR;
  return ImageFormat::Other;
}

namespace
{
// The whole file in `bytes`; false when it cannot be read or is empty or
// larger than 256 MB (such files stream through libpng or OpenEXR instead
// of being held whole, and those name what is wrong).
bool readWholeFile(const std::string& path, std::vector<unsigned char>& bytes)
{
  std::FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp)
    return false;
  long size = -1;
  if (std::fseek(fp, 0, SEEK_END) == 0)
    size = std::ftell(fp);
  bool read = size > 0 && size <= (256L << 20) && std::fseek(fp, 0, SEEK_SET) == 0;
  if (read)
  {
    bytes.resize(static_cast<size_t>(size));
    read = std::fread(bytes.data(), 1, bytes.size(), fp) == bytes.size();
  }
  std::fclose(fp);
  return read;
}

// Writes `bytes` to `temporaryPath`; errors name `path`.
void writeWholeFile(const std::string& path, const std::string& temporaryPath, const std::vector<unsigned char>& bytes)
{
  std::FILE* fp = std::fopen(temporaryPath.c_str(), "wb");
  if (!fp)
    throw LensError(path + ": cannot open for writing (" + std::strerror(errno) + ")");
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), fp) == bytes.size();
  const int writeErrno = errno;
  const bool closed = std::fclose(fp) == 0;
  if (!written || !closed)
    throw LensError(path + ": writing failed (" + std::strerror(written ? errno : writeErrno) + ")");
}

// The common files, whole in memory, through PngCodec.h; false (nothing
// read) for a file it leaves to libpng.
bool readPngFast(const std::string& path, png_uint_32& w, png_uint_32& h, int& channels, int& bits,
  std::vector<unsigned char>& pixels)
{
  std::vector<unsigned char> bytes;
  PngLayout layout;
  if (!readWholeFile(path, bytes) || !scanPng(bytes.data(), bytes.size(), layout))
    return false;
  checkImageHeader(path, static_cast<int>(layout.width), static_cast<int>(layout.height), 1, layout.channels);
  if (!decodePngRows(bytes.data(), layout, pixels))
    return false;
  w = layout.width;
  h = layout.height;
  channels = layout.channels;
  bits = layout.bitDepth;
  return true;
}

// Any other file, and those readPngFast found damaged: libpng reads them or
// says what is wrong. `pixels` as readPngFast leaves them.
void readPngWithLibpng(const std::string& path, png_uint_32& w, png_uint_32& h, int& channels, int& bits,
  std::vector<unsigned char>& pixels)
{
  PngFile r;
  r.fp = std::fopen(path.c_str(), "rb");
  if (!r.fp)
    throw LensError(path + ": cannot open (" + std::strerror(errno) + ")");
  unsigned char sig[8];
  if (std::fread(sig, 1, 8, r.fp) != 8 || png_sig_cmp(sig, 0, 8) != 0)
  {
    std::fclose(r.fp);
    throw LensError(path + ": not a readable image (not a PNG file)");
  }
  r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &r, pngError, pngWarning);
  r.info = r.png ? png_create_info_struct(r.png) : nullptr;
  auto done = [&] {
    png_destroy_read_struct(&r.png, &r.info, nullptr);
    std::fclose(r.fp);
  };
  if (!r.info || !pngReadHeader(r, w, h, channels, bits))
  {
    const std::string why = r.message;
    done();
    throw LensError(path + ": not a readable image (" + (why.empty() ? "corrupt PNG header" : why) + ")");
  }
  try
  {
    checkImageHeader(path, static_cast<int>(w), static_cast<int>(h), 1, channels);
  }
  catch (...)
  {
    done();
    throw;
  }
  const size_t rowBytes = png_get_rowbytes(r.png, r.info);
  pixels.assign(rowBytes * h, 0);
  std::vector<png_bytep> rows(h);
  for (png_uint_32 y = 0; y < h; ++y)
    rows[y] = pixels.data() + y * rowBytes;
  if (!pngReadRows(r, rows.data()))
  {
    const std::string why = r.message;
    done();
    throw LensError(path + ": could not read the pixels (" + (why.empty() ? "truncated or corrupt" : why) + ")");
  }
  done();
}
} // namespace

PlanarImage readPng(const std::string& path, ImageFileInfo* info, const std::array<float, 256>* codeValues)
{
  png_uint_32 w = 0, h = 0;
  int channels = 0, bits = 0;
  std::vector<unsigned char> pixels;
  if (!readPngFast(path, w, h, channels, bits, pixels))
    readPngWithLibpng(path, w, h, channels, bits, pixels);
  const size_t rowBytes = size_t(w) * channels * (bits / 8);
  PlanarImage img(static_cast<int>(w), static_cast<int>(h), channels);
  // The stored codes over their range, as OpenImageIO converts them.
  if (bits == 16)
  {
    const auto* s = reinterpret_cast<const uint16_t*>(pixels.data());
    for (int c = 0; c < channels; ++c)
    {
      float* d = img.channel(c);
      for (size_t y = 0; y < h; ++y)
        for (size_t x = 0; x < w; ++x)
          d[y * w + x] = static_cast<float>(s[y * (rowBytes / 2) + x * channels + c]) * (1.0f / 65535.0f);
    }
  }
  else
  {
    std::array<float, 256> byCode;
    for (int k = 0; k < 256; ++k)
      byCode[static_cast<size_t>(k)] = codeValues ? (*codeValues)[static_cast<size_t>(k)]
                                                  : static_cast<float>(k) * (1.0f / 255.0f);
    for (int c = 0; c < channels; ++c)
    {
      float* d = img.channel(c);
      for (size_t y = 0; y < h; ++y)
        for (size_t x = 0; x < w; ++x)
          d[y * w + x] = byCode[pixels[y * rowBytes + x * channels + c]];
    }
  }
  if (info)
  {
    info->format = "png";
    info->bitsPerSample = bits;
    info->isFloat = false;
    info->channelNames = channels == 1 ? std::vector<std::string>{ "Y" }
      : channels == 2                  ? std::vector<std::string>{ "Y", "A" }
      : channels == 3                  ? std::vector<std::string>{ "R", "G", "B" }
                                       : std::vector<std::string>{ "R", "G", "B", "A" };
    info->alphaChannel = channels == 2 ? 1 : channels == 4 ? 3 : -1;
    info->codeValuesApplied = codeValues && bits == 8;
  }
  return img;
}

void writePng(const std::string& path, const std::string& temporaryPath, const PlanarImage& image,
  const std::map<std::string, std::string>& attributes)
{
  const int C = image.channels;
  if (image.width <= 0 || image.height <= 0)
    return writePngCodes(path, temporaryPath, nullptr, image.width, image.height, C, attributes); // throws
  const size_t W = static_cast<size_t>(image.width), H = static_cast<size_t>(image.height);
  std::vector<unsigned char> pixels(W * H * C);
  for (int c = 0; c < C; ++c)
  {
    const float* s = image.channel(c);
    for (size_t i = 0; i < W * H; ++i)
    {
      // Clamped and rounded as OpenImageIO quantises: v * 255 + 0.5, truncated.
      const float v = s[i];
      const float q = v > 0.0f ? std::min(v * 255.0f + 0.5f, 255.0f) : 0.0f;
      pixels[i * C + c] = static_cast<unsigned char>(q);
    }
  }
  writePngCodes(path, temporaryPath, pixels.data(), image.width, image.height, C, attributes);
}

void writePngCodes(const std::string& path, const std::string& temporaryPath, const unsigned char* samples, int width,
  int height, int C, const std::map<std::string, std::string>& attributes)
{
  if (C > 4)
    throw LensError(path + ": PNG holds at most 4 channels, the image has " + std::to_string(C));
  if (width <= 0 || height <= 0)
    throw LensError(path + ": writing failed (an empty image, " + std::to_string(width) + " x " +
      std::to_string(height) + ")");
  // Text chunks: keys of 1 to 79 Latin-1 characters; "oiio:ColorSpace" sRGB
  // becomes the sRGB chunk, as OpenImageIO writes it.
  std::vector<std::pair<std::string, std::string>> text;
  bool srgb = false;
  for (const auto& [k, v] : attributes)
  {
    if (k == "oiio:ColorSpace")
    {
      srgb = v == "sRGB";
      continue;
    }
    if (k.empty() || k.size() > 79 || k == "compression")
      continue;
    text.emplace_back(k == "ImageDescription" ? "Description" : k, v);
  }
  std::vector<unsigned char> bytes;
  try
  {
    bytes = encodePng(samples, width, height, C, srgb, text);
  }
  catch (const std::bad_alloc&)
  {
    throw;
  }
  catch (const std::exception& e)
  {
    throw LensError(path + ": writing failed (" + e.what() + ")");
  }
  writeWholeFile(path, temporaryPath, bytes);
}

namespace
{
// An OpenEXR channel as lenssim orders them; type as OpenEXR's PixelType
// (0 uint, 1 half, 2 float), `order` its place in the file.
struct ExrChan
{
  std::string name;
  int type;
  size_t order;
};

// R G B A first within each layer, others in file order.
void sortExrChannels(std::vector<ExrChan>& chans)
{
  std::stable_sort(chans.begin(), chans.end(), [](const ExrChan& a, const ExrChan& b) {
    const std::string la = layerOf(a.name), lb = layerOf(b.name);
    if (la != lb)
      return la < lb;
    return channelRank(a.name) < channelRank(b.name);
  });
}

void describeExr(const std::vector<ExrChan>& chans, ImageFileInfo* info)
{
  if (!info)
    return;
  bool anyFloat = false, anyUint = false;
  for (const auto& c : chans)
  {
    anyFloat = anyFloat || c.type == Imf::FLOAT;
    anyUint = anyUint || c.type == Imf::UINT;
  }
  info->format = "openexr";
  info->bitsPerSample = anyFloat || anyUint ? 32 : 16;
  info->isFloat = !anyUint;
  info->channelNames.clear();
  info->alphaChannel = -1;
  for (size_t c = 0; c < chans.size(); ++c)
  {
    info->channelNames.push_back(chans[c].name);
    if (info->alphaChannel < 0 && channelRank(chans[c].name) == 3 && layerOf(chans[c].name).empty())
      info->alphaChannel = static_cast<int>(c);
  }
}

// Through ExrCodec.h, whole in memory; false (nothing read) for a file it
// leaves to OpenEXR. Throws checkImageHeader's errors and names an attribute
// that runs past the end (exrAttributeBeyondEnd).
bool readExrFast(const std::string& path, ImageFileInfo* info, PlanarImage& img)
{
  std::vector<unsigned char> bytes;
  ExrLayout layout;
  if (!readWholeFile(path, bytes))
    return false;
  // Named here, not left to OpenEXR: it would allocate what the size states.
  ExrAttributeSize bad;
  if (exrAttributeBeyondEnd(bytes.data(), bytes.size(), bad))
    throw LensError(path + ": OpenEXR header attribute '" + bad.name + "' states " + std::to_string(bad.stated) +
      " bytes, but " + std::to_string(bad.left) + " are left in the file: the file is damaged or cut short");
  if (!scanExr(bytes.data(), bytes.size(), layout))
    return false;
  std::vector<ExrChan> chans;
  for (const auto& c : layout.channels)
    chans.push_back({ c.name, static_cast<int>(c.type), chans.size() });
  sortExrChannels(chans);
  checkImageHeader(path, static_cast<int>(std::min<int64_t>(layout.width, 1LL << 30)),
    static_cast<int>(std::min<int64_t>(layout.height, 1LL << 30)), 1, static_cast<int>(chans.size()));
  PlanarImage out(static_cast<int>(layout.width), static_cast<int>(layout.height), static_cast<int>(chans.size()));
  std::vector<float*> planes(chans.size());
  for (size_t c = 0; c < chans.size(); ++c)
    planes[chans[c].order] = out.channel(static_cast<int>(c));
  if (!decodeExr(bytes.data(), bytes.size(), layout, planes))
    return false;
  describeExr(chans, info);
  img = std::move(out);
  return true;
}

PlanarImage readExrWithOpenExr(const std::string& path, ImageFileInfo* info)
{
  try
  {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    if (header.hasType() && (header.type() == Imf::DEEPSCANLINE || header.type() == Imf::DEEPTILE))
      throw LensError(path + ": a deep OpenEXR image; lenssim reads flat images");
    const Imath::Box2i dw = header.dataWindow();
    const long long w = static_cast<long long>(dw.max.x) - dw.min.x + 1, h = static_cast<long long>(dw.max.y) - dw.min.y + 1;
    std::vector<ExrChan> chans;
    for (auto it = header.channels().begin(); it != header.channels().end(); ++it)
    {
      if (it.channel().xSampling != 1 || it.channel().ySampling != 1)
        throw LensError(path + ": channel " + it.name() + " is subsampled; lenssim reads full-resolution channels");
      chans.push_back({ it.name(), static_cast<int>(it.channel().type), chans.size() });
    }
    sortExrChannels(chans);
    checkImageHeader(path, static_cast<int>(std::min<long long>(w, 1LL << 30)),
      static_cast<int>(std::min<long long>(h, 1LL << 30)), 1, static_cast<int>(chans.size()));
    PlanarImage img(static_cast<int>(w), static_cast<int>(h), static_cast<int>(chans.size()));
    Imf::FrameBuffer fb;
    for (size_t c = 0; c < chans.size(); ++c)
    {
      // The slice's origin is the data window's (min.x, min.y).
      char* base = reinterpret_cast<char*>(img.channel(static_cast<int>(c))) -
        (static_cast<ptrdiff_t>(dw.min.x) + static_cast<ptrdiff_t>(dw.min.y) * w) * static_cast<ptrdiff_t>(sizeof(float));
      fb.insert(chans[c].name.c_str(), Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * w));
    }
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    describeExr(chans, info);
    return img;
  }
  catch (const LensError&)
  {
    throw;
  }
  catch (const std::exception& e)
  {
    throw LensError(path + ": not a readable OpenEXR image (" + e.what() + ")");
  }
}
} // namespace

PlanarImage readExr(const std::string& path, ImageFileInfo* info)
{
  PlanarImage img;
  if (readExrFast(path, info, img))
    return img;
  return readExrWithOpenExr(path, info);
}

namespace
{
// Writes the file through ExrCodec.h when it can: float channels, none,
// zips or zip, distinct names, attributes it may write (OpenEXR then names
// the problem with the others, as before). False when it leaves the file to
// OpenEXR.
bool writeExrFast(const std::string& path, const std::string& temporaryPath, const PlanarImage& image,
  const std::vector<std::string>& names, const std::map<std::string, std::string>& attributes)
{
  int compression = 3;
  std::vector<std::pair<std::string, std::string>> text;
  for (const auto& [k, v] : attributes)
  {
    if (k == "compression")
    {
      if (v == "none")
        compression = 0;
      else if (v == "zips")
        compression = 2;
      else if (v != "zip")
        return false;
    }
    else if (k.rfind("oiio:", 0) == 0 || k == "DateTime")
      continue; // as writeExrWithOpenExr
    else
      text.emplace_back(k, v);
  }
  std::vector<ExrPlane> planes;
  for (int c = 0; c < image.channels; ++c)
    planes.push_back({ names[static_cast<size_t>(c)], image.channel(c) });
  std::vector<unsigned char> bytes;
  try
  {
    bytes = encodeExr(image.width, image.height, compression, planes, text);
  }
  catch (const std::invalid_argument&)
  {
    return false; // a name twice or reserved, an empty image: OpenEXR says what
  }
  writeWholeFile(path, temporaryPath, bytes);
  return true;
}

void writeExrWithOpenExr(const std::string& path, const std::string& temporaryPath, const PlanarImage& image,
  const std::vector<std::string>& names, const std::map<std::string, std::string>& attributes)
{
  static const std::map<std::string, Imf::Compression> kCompression = { { "none", Imf::NO_COMPRESSION },
    { "rle", Imf::RLE_COMPRESSION }, { "zips", Imf::ZIPS_COMPRESSION }, { "zip", Imf::ZIP_COMPRESSION },
    { "piz", Imf::PIZ_COMPRESSION }, { "pxr24", Imf::PXR24_COMPRESSION }, { "b44", Imf::B44_COMPRESSION },
    { "b44a", Imf::B44A_COMPRESSION }, { "dwaa", Imf::DWAA_COMPRESSION }, { "dwab", Imf::DWAB_COMPRESSION } };
  try
  {
    Imf::Header header(image.width, image.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const auto& [k, v] : attributes)
    {
      if (k == "compression")
      {
        auto it = kCompression.find(v);
        if (it == kCompression.end())
          throw LensError(path + ": OpenEXR compression '" + v + "' unknown");
        header.compression() = it->second;
      }
      else if (k.rfind("oiio:", 0) == 0 || k == "DateTime")
        continue; // OpenImageIO's own hints; no time stamp (the same frame writes the same bytes)
      else
        header.insert(k, Imf::StringAttribute(v));
    }
    Imf::FrameBuffer fb;
    for (int c = 0; c < image.channels; ++c)
    {
      header.channels().insert(names[static_cast<size_t>(c)], Imf::Channel(Imf::FLOAT));
      fb.insert(names[static_cast<size_t>(c)],
        Imf::Slice(Imf::FLOAT, const_cast<char*>(reinterpret_cast<const char*>(image.channel(c))), sizeof(float),
          sizeof(float) * static_cast<size_t>(image.width)));
    }
    Imf::OutputFile file(temporaryPath.c_str(), header);
    file.setFrameBuffer(fb);
    file.writePixels(image.height);
  }
  catch (const LensError&)
  {
    throw;
  }
  catch (const std::exception& e)
  {
    throw LensError(path + ": writing failed (" + e.what() + ")");
  }
}
} // namespace

void writeExr(const std::string& path, const std::string& temporaryPath, const PlanarImage& image,
  const std::vector<std::string>& channelNames, const std::map<std::string, std::string>& attributes)
{
  const std::vector<std::string> names = static_cast<int>(channelNames.size()) == image.channels
    ? channelNames
    : defaultChannelNames(image.channels);
  if (!writeExrFast(path, temporaryPath, image, names, attributes))
    writeExrWithOpenExr(path, temporaryPath, image, names, attributes);
}
} // namespace lenssim
