#pragma once
// Reader for the text listing of a Zemax (OpticStudio) "FFT PSF" analysis, as
// far as its layout is publicly described: a header with lines such as
//   Data spacing is 0.264 um.
//   Image grid size: 128 by 128
//   Center point is: row 65, column 65
// followed by the grid, one text row per image row, top row first. Exports
// are often UTF-16; both UTF-16 and 8-bit text are accepted. The centre given
// by the header (1-based) is moved to the geometric centre of the returned
// picture by zero padding, as lenssim's PSF convention requires.
#include "LensModel.h"

#include <string>

namespace lenssim
{
// True if the first bytes look like a Zemax PSF listing.
bool looksLikeZemaxListing(const std::string& bytes);
// Parses a listing held in memory; `label` names it in error messages.
PSFImage parseZemaxListing(const std::string& bytes, const std::string& label);
} // namespace lenssim
