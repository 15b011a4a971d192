# The numerical core: plain C++, no VTK types, tested directly.
add_library(LensSimCore
  Core/DisplayGeometry.cxx
  Core/PixelPSF.cxx
  Core/FFTWPlans.cxx
  Core/PSFMoments.cxx
  Core/Zernike.cxx
  Core/Refraction.cxx
  Core/WavefrontPSF.cxx
  Core/LensSurface.cxx
  Core/LensDesign.cxx
  Core/Distortion.cxx
  Core/DistortionWarp.cxx
  Core/LensGenerator.cxx
  Core/DepthDependentConvolution.cxx
  Core/ConvolutionWeights.cxx
  Core/DirectConvolution.cxx
  Core/AdaptiveConvolution.cxx
  Core/FFTConvolution.cxx
  Core/LowRankConvolution.cxx
  Core/DepthBuffer.cxx
  Core/PSFMosaic.cxx
  Core/ColorScale.cxx
  Core/FigureLayout.cxx
  Core/Binocular.cxx
  Core/ImageQuality.cxx
  Core/LensFigures.cxx
  Core/SimdKernels.cxx
  Core/InvariantConvolution.cxx)
target_include_directories(LensSimCore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/Core)
target_link_libraries(LensSimCore PUBLIC LensIO TBB::tbb Threads::Threads glm::glm PkgConfig::FFTW3F Eigen3::Eigen)

# VTK filters: thin adapters over the core.
add_library(LensSimFilters
  vtkDepthDependentConvolution.cxx
  vtkDistortionWarp.cxx
  vtkPixelPSFSource.cxx
  vtkZBufferToDistance.cxx)
include(GenerateExportHeader)
generate_export_header(LensSimFilters
  BASE_NAME LensSimFilters
  EXPORT_MACRO_NAME LENSSIMFILTERS_EXPORT
  EXPORT_FILE_NAME ${PROJECT_BINARY_DIR}/generated/LensSimFiltersModule.h)
target_include_directories(LensSimFilters PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(LensSimFilters PUBLIC LensSimCore
  VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel VTK::ImagingCore VTK::RenderingCore)
vtk_module_autoinit(TARGETS LensSimFilters MODULES VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel)
