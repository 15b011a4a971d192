#pragma once
// Lens model format, versions 1 and 2 (2 adds the deviation map): the
// manifest `lens.json`, its PSF files and its deviation file.
// Documentation/LensFormat.md is the specification; this is its reader and
// writer.
#include "LensModel.h"

#include <string>
#include <vector>

namespace lenssim
{
constexpr const char* kLensFormatName = "lenssim-psf-grid";
// The newest version this build reads and writes; a model without a deviation
// map is still written as version 1.
constexpr int kLensFormatVersion = 2;
// Refused up front: a manifest declaring more nodes than this is not a lens
// anyone measured or generated, and would exhaust memory before failing.
constexpr size_t kMaxNodes = 1000000;

// `path` is a lens.json or the folder holding one.
std::string manifestPathFor(const std::string& path);

// Parses and validates a manifest (without reading PSF files; psfs stays
// empty, files is filled). `label` names the manifest in messages. Warnings
// (unknown keys) are appended to `warnings` when given.
LensModel parseLensManifest(const std::string& text, const std::string& label,
  std::vector<std::string>* warnings = nullptr);

// Reads a lens model: manifest, then every PSF file (checked and normalised).
LensModel loadLensModel(const std::string& path, std::vector<std::string>* warnings = nullptr);

// The manifest of a model as JSON (what saveLensModel writes as lens.json).
Json lensManifestJson(const LensModel& model);

// Saves a model as folder `dir` (lens.json + one float32 EXR per node,
// lossless compression). The folder is staged beside `dir` and renamed into
// place, replacing an older one, so an interrupted save loses nothing.
// Node files are named psf_h{h}_v{v}_d{d}.exr.
void saveLensModel(const LensModel& model, const std::string& dir);

} // namespace lenssim
