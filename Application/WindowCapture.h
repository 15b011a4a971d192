#pragma once
// VTK images and render windows as pictures (top-down planar, the core's
// layout): the one place that flips VTK's bottom-up rows for the application.
#include "ImageFile.h"

class vtkImageData;
class vtkRenderWindow;

namespace lenssim
{
// Every component of the image's scalars times `scale`.
PlanarImage vtkImageToPicture(vtkImageData* image, double scale = 1.0);
// The same into `into` (its storage kept where the size allows: a frame loop
// refills the same pictures), without `margin` pixels on each side; rows in
// parallel.
void vtkImageToPicture(vtkImageData* image, double scale, PlanarImage& into, int margin = 0);
// 8-bit sRGB colour (the render window's) into two pictures in one pass:
// `codes`, its values / 255 (as vtkImageToPicture with scale 1 / 255), and
// `linear`, those decoded (decodeSrgbInPlace of them, the same floats), by
// tables of the 256 codes; other images take those two calls.
void vtkSrgbImageToPictures(vtkImageData* image, int margin, PlanarImage& codes, PlanarImage& linear);
// The window's back buffer as last rendered, RGB, 8-bit values / 255 (sRGB as
// displayed): render the window first; this does not render it again.
PlanarImage captureWindow(vtkRenderWindow* window);
} // namespace lenssim
