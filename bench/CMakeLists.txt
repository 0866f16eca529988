file(GLOB sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp")
if(NOT sources)
  return()
endif()
add_executable(anatomirror_bench ${sources})
target_link_libraries(anatomirror_bench PRIVATE anatomirror_track anatomirror_synth anatomirror_io
                      anatomirror_metrics anatomirror_anatomy anatomirror_render anatomirror_kinect anatomirror_correct anatomirror_calibrate opencv::core benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(anatomirror_bench PRIVATE ANATOMIRROR_SHARED_DATA="${ANATOMIRROR_SHARED_DATA}")
