cmake_minimum_required(VERSION 3.22)
project(anatomirror VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(ANATOMIRROR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ANATOMIRROR_BUILD_TESTS "Build the tests" ON)
option(ANATOMIRROR_BUILD_BENCH "Build the benchmarks" ON)
option(ANATOMIRROR_FUZZ "Build the libFuzzer targets (clang)" OFF)
option(ANATOMIRROR_TSAN "Build with ThreadSanitizer" OFF)

if(ANATOMIRROR_FUZZ)
  # Coverage for libFuzzer and the sanitizers on every target, so the library is fuzzed too.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ANATOMIRROR_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ANATOMIRROR_TSAN)
  if(ANATOMIRROR_SANITIZE OR ANATOMIRROR_FUZZ)
    message(FATAL_ERROR "ANATOMIRROR_TSAN cannot be combined with ANATOMIRROR_SANITIZE or ANATOMIRROR_FUZZ")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
add_compile_options(-Wall -Wextra -Wpedantic)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nanoflann REQUIRED)  # the k-d tree of the skin registration's ICP (calibrate)

# Shared data (../shared/data) for tests on real files; tests skip when it is absent.
set(ANATOMIRROR_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Real test data")
get_filename_component(ANATOMIRROR_SHARED_DATA "${ANATOMIRROR_SHARED_DATA}" ABSOLUTE)

include(cmake/modules.cmake)
include(cmake/dependencies.cmake)

# The library, one target per module, following the data (see docs/architecture.md).
anatomirror_module(core    PUBLIC Eigen3::Eigen)
# liblo decodes and encodes OSC (the osc:// skeleton streams, io/osc.hpp); Debian ships pkg-config only.
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
# libavformat/libavcodec read Azure Kinect / Orbbec Femto recordings (.mkv, io/mkv.hpp) without the SDK.
pkg_check_modules(LIBAV REQUIRED IMPORTED_TARGET libavformat libavcodec libavutil)
anatomirror_module(io      PUBLIC anatomirror_core PRIVATE nlohmann_json::nlohmann_json
                   opencv::core opencv::imgproc opencv::imgcodecs opencv::videoio PkgConfig::LIBLO Threads::Threads
                   PkgConfig::LIBAV)
anatomirror_module(track   PUBLIC anatomirror_core)
anatomirror_module(synth   PUBLIC anatomirror_core anatomirror_io anatomirror_track)
# The links follow the includes (docs/architecture.md draws this graph).
anatomirror_module(metrics PUBLIC anatomirror_core anatomirror_track anatomirror_anatomy anatomirror_correct)
anatomirror_module(anatomy PUBLIC anatomirror_core anatomirror_track anatomirror_io
                   PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
# Only render (and apps) include GL or window headers.
anatomirror_module(render  PUBLIC anatomirror_anatomy PRIVATE OpenGL::OpenGL OpenGL::EGL glfw)
# GLSL from shaders/, embedded at build time (shaders/embed.cmake) into a generated source.
file(GLOB anatomirror_shaders CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/shaders/*.vert"
     "${CMAKE_SOURCE_DIR}/shaders/*.frag" "${CMAKE_SOURCE_DIR}/shaders/*.glsl")
add_custom_command(OUTPUT "${CMAKE_BINARY_DIR}/generated/render/shaders.cpp"
  COMMAND ${CMAKE_COMMAND} "-DOUTPUT=${CMAKE_BINARY_DIR}/generated/render/shaders.cpp"
          "-DSHADERS=${anatomirror_shaders}" -P "${CMAKE_SOURCE_DIR}/shaders/embed.cmake"
  DEPENDS ${anatomirror_shaders} "${CMAKE_SOURCE_DIR}/shaders/embed.cmake"
  COMMENT "Embedding shaders" VERBATIM)
target_sources(anatomirror_render PRIVATE "${CMAKE_BINARY_DIR}/generated/render/shaders.cpp")
# Image-space correction (paper §5): contours, features, thin-plate splines, cage warps, layering, η.
anatomirror_module(correct PUBLIC anatomirror_render anatomirror_anatomy anatomirror_core
                   PRIVATE opencv::core opencv::imgproc Threads::Threads)
# Calibration (paper §2): poses, bone fits, silhouette, the user's body size, skin registration,
# anatomy transfer.
anatomirror_module(calibrate PUBLIC anatomirror_anatomy anatomirror_track anatomirror_io anatomirror_core
                   PRIVATE nanoflann::nanoflann)
# The virtual Kinect: subjects, sensor simulation (rendered depth, colour, body index), sessions.
anatomirror_module(kinect  PUBLIC anatomirror_render anatomirror_anatomy anatomirror_synth anatomirror_io
                   anatomirror_track
                   PRIVATE anatomirror_correct nlohmann_json::nlohmann_json opencv::core opencv::imgproc opencv::imgcodecs Threads::Threads)

# The mirror's per-frame loop (track → anatomy → render → correct → composite) and how frames
# reach it (offline or in real time, dropping what it cannot take).
anatomirror_module(pipeline PUBLIC anatomirror_correct anatomirror_track anatomirror_io anatomirror_anatomy
                   anatomirror_render anatomirror_core PRIVATE opencv::core opencv::imgproc Threads::Threads)

add_executable(anatomirror apps/anatomirror.cpp apps/track_command.cpp apps/anthropometry_command.cpp
               apps/model_command.cpp apps/render_command.cpp apps/view_command.cpp apps/synth_command.cpp
               apps/inspect_command.cpp apps/run_command.cpp apps/calibrate_command.cpp
               apps/send_command.cpp)
target_link_libraries(anatomirror PRIVATE anatomirror_pipeline anatomirror_io anatomirror_synth anatomirror_track anatomirror_kinect
                      anatomirror_correct anatomirror_calibrate
                      anatomirror_metrics anatomirror_anatomy anatomirror_render CLI11::CLI11
                      nlohmann_json::nlohmann_json opencv::core opencv::imgproc opencv::imgcodecs
                      opencv::videoio glfw OpenGL::OpenGL PkgConfig::IMGUI)
target_compile_definitions(anatomirror PRIVATE ANATOMIRROR_VERSION="${PROJECT_VERSION}")

# Developer tool: CPU plates of the generated anatomy (no GL needed).
add_executable(anatomirror_preview tools/preview.cpp)
target_link_libraries(anatomirror_preview PRIVATE anatomirror_anatomy CLI11::CLI11 opencv::core opencv::imgproc
                      opencv::imgcodecs)
# Developer tool: the NTU files' fitted cameras against the fixed Kinect v2 models (docs/BENCHMARKS.md).
add_executable(anatomirror_ntu_cameras tools/ntu_cameras.cpp)
target_link_libraries(anatomirror_ntu_cameras PRIVATE anatomirror_io opencv::core opencv::imgproc opencv::imgcodecs)
# Developer tool: the silhouette from depth against the virtual Kinect's truth (docs/BENCHMARKS.md).
add_executable(anatomirror_silhouette_check tools/silhouette_check.cpp)
target_link_libraries(anatomirror_silhouette_check PRIVATE anatomirror_io opencv::core opencv::imgcodecs)

if(ANATOMIRROR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ANATOMIRROR_FUZZ)
  add_subdirectory(fuzz)
endif()
if(ANATOMIRROR_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(bench)
  endif()
endif()
