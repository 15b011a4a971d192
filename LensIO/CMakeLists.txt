# LensIO: the lens model, its file format and image files. No VTK.
add_library(LensIO
  AtomicFile.cxx
  ColorImage.cxx
  ImageFile.cxx
  LensManifest.cxx
  LensModel.cxx
  MemoryLimit.cxx
  ModelImport.cxx
  SceneFile.cxx
  StudyFile.cxx
  VideoFile.cxx
  ZemaxPSF.cxx)
target_include_directories(LensIO PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(LensIO
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::OIIO PkgConfig::FFMPEG
  PUBLIC PkgConfig::ASSIMP Threads::Threads)
