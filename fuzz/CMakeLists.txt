# libFuzzer targets (clang only): cmake -DANATOMIRROR_FUZZ=ON with CXX=clang++.
add_executable(reader_fuzz reader_fuzz.cpp)
target_link_libraries(reader_fuzz PRIVATE anatomirror_io)
target_compile_options(reader_fuzz PRIVATE -fsanitize=fuzzer)
target_link_options(reader_fuzz PRIVATE -fsanitize=fuzzer)
