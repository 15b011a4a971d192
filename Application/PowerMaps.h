#pragma once
// What lens designers look at: maps of mean add power (spherical equivalent
// beyond the distance prescription) and of cylinder across the lens, with
// iso-lines every 0.5 D and a legend, made with VTK (contour filter, colour
// map) and saved as PNG: `lenssim make-lens ... --maps DIR`.
#include "LensGenerator.h"

#include <string>

namespace lenssim
{
// Writes DIR/mean-add.png and DIR/cylinder.png (and DIR/power-maps.csv with the
// sampled values). Needs an X display (started privately if none).
std::string writePowerMaps(const LensGeneratorOptions& options, const std::string& dir, const std::string& commandLine);
} // namespace lenssim
