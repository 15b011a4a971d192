# libFuzzer harnesses for the lens manifest parser and the PSF/image loaders,
# built with clang, AddressSanitizer and UndefinedBehaviorSanitizer. A project
# of its own (no VTK), so that only LensIO is instrumented:
#   cmake -S Testing/Fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang
#   cmake --build build-fuzz
#   build-fuzz/FuzzManifest -max_total_time=600 Testing/Fuzz/corpus/manifest
cmake_minimum_required(VERSION 3.16)
project(lenssim_fuzz LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzzers need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
set(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../..)
set(PROJECT_VERSION 0.1.0)
set(CMAKE_SOURCE_DIR_SAVED ${CMAKE_SOURCE_DIR})
set(CMAKE_SOURCE_DIR ${ROOT})
configure_file(${ROOT}/LensIO/LensSimVersion.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/LensSimVersion.h @ONLY)
set(CMAKE_SOURCE_DIR ${CMAKE_SOURCE_DIR_SAVED})
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
pkg_check_modules(OPENEXR REQUIRED IMPORTED_TARGET OpenEXR)
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
pkg_check_modules(DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
find_package(nlohmann_json 3.10 REQUIRED)
set(SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1)
add_library(LensIOFuzz STATIC
  ${ROOT}/LensIO/AtomicFile.cxx ${ROOT}/LensIO/ColorImage.cxx ${ROOT}/LensIO/ImageFile.cxx
  ${ROOT}/LensIO/ImageFormats.cxx ${ROOT}/LensIO/PngCodec.cxx ${ROOT}/LensIO/ExrCodec.cxx ${ROOT}/LensIO/OIIOModule.cxx
  ${ROOT}/LensIO/LensManifest.cxx ${ROOT}/LensIO/LensModel.cxx ${ROOT}/LensIO/MemoryLimit.cxx ${ROOT}/LensIO/ZemaxPSF.cxx ${ROOT}/LensIO/CsvLine.cxx)
target_include_directories(LensIOFuzz PUBLIC ${ROOT}/LensIO ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(LensIOFuzz PUBLIC nlohmann_json::nlohmann_json PkgConfig::OPENEXR PkgConfig::PNG PkgConfig::DEFLATE ${CMAKE_DL_LIBS})
# The formats lenssim does not read itself, through OpenImageIO's module as
# in lenssim (not instrumented: OpenImageIO is not lenssim's code).
add_library(lenssim_oiio MODULE ${ROOT}/LensIO/OIIOPlugin.cxx)
target_include_directories(lenssim_oiio PRIVATE ${ROOT}/LensIO)
target_link_libraries(lenssim_oiio PRIVATE PkgConfig::OIIO)
set_target_properties(lenssim_oiio PROPERTIES CXX_VISIBILITY_PRESET hidden)
target_compile_definitions(LensIOFuzz PRIVATE LENSSIM_OIIO_MODULE_PATH="$<TARGET_FILE:lenssim_oiio>")
add_dependencies(LensIOFuzz lenssim_oiio)
target_compile_options(LensIOFuzz PRIVATE ${SAN} -fsanitize=fuzzer-no-link)
foreach(name FuzzManifest FuzzZemax FuzzImage)
  add_executable(${name} ${name}.cxx)
  target_link_libraries(${name} PRIVATE LensIOFuzz)
  target_compile_options(${name} PRIVATE ${SAN} -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
