find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per module: tests/<module>/*_test.cpp.
function(anatomirror_module_tests module)
  file(GLOB sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp")
  if(NOT sources)
    return()
  endif()
  add_executable(${module}_tests ${sources})
  target_link_libraries(${module}_tests PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  # src/ too: white-box tests of private helpers (e.g. the anatomy generator's shape kit).
  target_include_directories(${module}_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_SOURCE_DIR}/src")
  target_compile_definitions(${module}_tests PRIVATE
    ANATOMIRROR_SHARED_DATA="${ANATOMIRROR_SHARED_DATA}"
    ANATOMIRROR_BINARY="$<TARGET_FILE:anatomirror>"
    ANATOMIRROR_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  # Under ASan, LeakSanitizer is off for the tests that load Mesa (render, kinect, correct, and apps, whose CLI
  # runs render and view): llvmpipe's LLVM JIT keeps small allocations whose stacks end in JIT
  # code, which LSan can neither attribute nor suppress. Address and UB checks stay on.
  set(env "")
  if(ANATOMIRROR_SANITIZE AND module MATCHES "^(render|kinect|correct|apps)$")
    set(env ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
  endif()
  gtest_discover_tests(${module}_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${module} ${env})
endfunction()

anatomirror_module_tests(core anatomirror_core)
anatomirror_module_tests(io anatomirror_io nlohmann_json::nlohmann_json opencv::core opencv::imgcodecs)
anatomirror_module_tests(synth anatomirror_synth anatomirror_io)
anatomirror_module_tests(track anatomirror_track anatomirror_metrics anatomirror_synth anatomirror_io)
anatomirror_module_tests(metrics anatomirror_metrics anatomirror_synth anatomirror_io)
anatomirror_module_tests(anatomy anatomirror_anatomy anatomirror_synth anatomirror_io)
anatomirror_module_tests(render anatomirror_render anatomirror_anatomy)
anatomirror_module_tests(kinect anatomirror_kinect nlohmann_json::nlohmann_json)
anatomirror_module_tests(correct anatomirror_correct anatomirror_synth opencv::core)
anatomirror_module_tests(calibrate anatomirror_calibrate)
anatomirror_module_tests(pipeline anatomirror_pipeline anatomirror_synth anatomirror_io)
anatomirror_module_tests(apps anatomirror_core nlohmann_json::nlohmann_json opencv::core opencv::videoio)
