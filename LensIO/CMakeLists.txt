# LensIO: the lens model, its file format and image files. No VTK.
add_library(LensIO
  AtomicFile.cxx
  ColorImage.cxx
  CsvLine.cxx
  ExrCodec.cxx
  ImageFile.cxx
  ImageFormats.cxx
  LensError.cxx
  PngCodec.cxx
  LensManifest.cxx
  LensModel.cxx
  MemoryLimit.cxx
  ModelImport.cxx
  OIIOModule.cxx
  SceneFile.cxx
  StudyFile.cxx
  VideoFile.cxx
  ZemaxPSF.cxx)
target_include_directories(LensIO PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(LensIO
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::OPENEXR PkgConfig::PNG PkgConfig::DEFLATE PkgConfig::FFMPEG ${CMAKE_DL_LIBS}
  PUBLIC PkgConfig::ASSIMP Threads::Threads)

# OpenImageIO's module, beside the lenssim executable (where the loader looks
# first after LENSSIM_OIIO_MODULE), and its path in this build for the tests.
add_library(lenssim_oiio MODULE OIIOPlugin.cxx)
target_include_directories(lenssim_oiio PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lenssim_oiio PRIVATE PkgConfig::OIIO)
set_target_properties(lenssim_oiio PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/Application
  CXX_VISIBILITY_PRESET hidden)
target_compile_definitions(LensIO PRIVATE LENSSIM_OIIO_MODULE_PATH="${PROJECT_BINARY_DIR}/Application/liblenssim_oiio.so")
add_dependencies(LensIO lenssim_oiio)
