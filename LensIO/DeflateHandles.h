#pragma once
// libdeflate's compressor and decompressor as owning handles, for the PNG
// and OpenEXR codecs (PngCodec.cxx, ExrCodec.cxx). Internal to LensIO.
#include <libdeflate.h>

#include <memory>

namespace lenssim
{
struct FreeDeflateCompressor
{
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};
struct FreeDeflateDecompressor
{
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};
using DeflateCompressor = std::unique_ptr<libdeflate_compressor, FreeDeflateCompressor>;
using DeflateDecompressor = std::unique_ptr<libdeflate_decompressor, FreeDeflateDecompressor>;
} // namespace lenssim
