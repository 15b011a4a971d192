#pragma once
// PNG and OpenEXR read and written directly (PngCodec.h with libpng behind
// it, ExrCodec.h with OpenEXR behind it), the formats lenssim writes and its
// lenses, scenes and studies use; other formats go through OpenImageIO's
// module (OIIOModule.h).
// Behind readImageFile and writeImageFile (ImageFile.h); internal to LensIO.
// Plain C++.
#include "ImageFile.h"

#include <array>
#include <map>
#include <string>
#include <vector>

namespace lenssim
{
enum class ImageFormat
{
  PNG,
  OpenEXR,
  Other
};
// By the file's first bytes (reading), or by its name's extension (writing).
ImageFormat imageFormatOfFile(const std::string& path);
ImageFormat imageFormatOfName(const std::string& path);

// The image's header: size, channels, sample type; then its pixels as
// planar float: 8- and 16-bit PNG samples / 255 or / 65535 as stored (no
// gamma, no alpha association), palettes and transparency expanded; OpenEXR
// channels of any type, the first part, its data window, R G B A first (as
// OpenImageIO orders them), then the others in the file's order. Throw
// LensError naming the file.
// readPng with codeValues: 8-bit samples as codeValues[code] (and
// info->codeValuesApplied set), 16-bit ones as above.
PlanarImage readPng(const std::string& path, ImageFileInfo* info, const std::array<float, 256>* codeValues);
PlanarImage readExr(const std::string& path, ImageFileInfo* info);

// The checks every reader makes on a header before reading pixels: a size
// within kMaxImageDimension, depth 1, at most 64 channels, memory for the
// pixels within the limit (MemoryLimit.h). Throws LensError naming the file.
void checkImageHeader(const std::string& path, int width, int height, int depth, int channels);

// Writes `temporaryPath`: PNG 8-bit (samples clamped to [0, 1], rounded;
// PngCodec.h: the "up" filter, libdeflate), attributes as text chunks; OpenEXR float32, zip unless the
// attribute "compression" names another (none, rle, zips, zip, piz, pxr24,
// b44, b44a, dwaa, dwab; none, zips and zip through ExrCodec.h), attributes
// as string attributes. Channels without
// names are Y (one) or R, G, B, A, channel4, ... Throws LensError naming
// `path`.
void writePng(const std::string& path, const std::string& temporaryPath, const PlanarImage& image,
  const std::map<std::string, std::string>& attributes);
// The same from 8-bit samples, interleaved (writePngSamples).
void writePngCodes(const std::string& path, const std::string& temporaryPath, const unsigned char* samples, int width,
  int height, int channels, const std::map<std::string, std::string>& attributes);
void writeExr(const std::string& path, const std::string& temporaryPath, const PlanarImage& image,
  const std::vector<std::string>& channelNames, const std::map<std::string, std::string>& attributes);
} // namespace lenssim
