cmake_minimum_required(VERSION 3.16)
# VTK's Debian CMake config needs the C language enabled (it probes MPI_C).
project(lenssim VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LENSSIM_BUILD_TESTING "Build the test suite" ON)

# --- Third-party libraries (Debian packages; see README "Libraries") -------
find_package(PkgConfig REQUIRED)
# OpenImageIO's exported CMake target names /usr/include/opencv4, which Debian
# does not install with it: use its pkg-config module instead.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# PNG and OpenEXR directly (LensIO/ImageFormats.h); OpenImageIO only in a
# module loaded on first use for other formats (LensIO/OIIOModule.h).
pkg_check_modules(OPENEXR REQUIRED IMPORTED_TARGET OpenEXR)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
# libdeflate compresses and inflates the PNGs' pixels (LensIO/PngCodec.h).
pkg_check_modules(DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
# FFmpeg (Debian 12: libavcodec 59) for H.264 video; Debian's VTK has no FFMPEG writer.
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libswscale libavutil)
# The Open Asset Import Library (Debian 12: 5.2.5) reads the model formats.
pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(glm REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(Threads REQUIRED)
# Debian's VTK config looks for MPI's C bindings; find them first.
find_package(MPI COMPONENTS C)
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel CommonExecutionModel CommonMisc
  ImagingCore IOImage
  RenderingCore RenderingOpenGL2 InteractionStyle RenderingFreeType RenderingAnnotation
  RenderingContextOpenGL2 IOImport IOGeometry IOPLY IOXML ChartsCore ViewsContext2D
  FiltersCore FiltersSources FiltersGeneral CommonTransforms CommonMath
  TestingRendering)

configure_file(${CMAKE_CURRENT_SOURCE_DIR}/LensIO/LensSimVersion.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/generated/LensSimVersion.h @ONLY)

add_subdirectory(LensIO)
add_subdirectory(Filters)
add_subdirectory(Application)

if(LENSSIM_BUILD_TESTING)
  enable_testing()
  add_subdirectory(Testing)
endif()
