# libFuzzer targets (clang only): cmake -DANATOMIRROR_FUZZ=ON with CXX=clang++. One target per
# family of readers (docs/RELIABILITY.md); `make fuzz` builds them, writes the seed corpora with
# fuzz_seeds and runs each for FUZZ_SECONDS.
function(anatomirror_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

anatomirror_fuzzer(reader_fuzz anatomirror_io)
anatomirror_fuzzer(osc_fuzz anatomirror_io)            # OSC datagrams: liblo decoding, the three schemas, frames         # NTU, BVH, Azure CSV, recording v1, ANSUR
anatomirror_fuzzer(recording_fuzz anatomirror_io)      # recording v2 folder with its images
anatomirror_fuzzer(anatomy_fuzz anatomirror_anatomy)   # OBJ, STL, glTF meshes and models, mappings
# read_ground_truth lives in kinect, which links render (GL, EGL, GLFW); it never calls GL.
anatomirror_fuzzer(ground_truth_fuzz anatomirror_kinect)
anatomirror_fuzzer(mkv_fuzz anatomirror_io)           # Azure Kinect .mkv and its calibration.json
anatomirror_fuzzer(k4abt_fuzz anatomirror_io)         # Azure Kinect body-tracking JSON

# The seed corpora, from the project's own writers and test fixtures (tests/io/io_fixtures.hpp).
add_executable(fuzz_seeds make_seeds.cpp)
target_include_directories(fuzz_seeds PRIVATE "${CMAKE_SOURCE_DIR}/tests")
target_link_libraries(fuzz_seeds PRIVATE anatomirror_io anatomirror_anatomy anatomirror_kinect
                      nlohmann_json::nlohmann_json PkgConfig::LIBAV opencv::core opencv::imgcodecs)
