# anatomirror_module(name [PUBLIC deps...] [PRIVATE deps...])
# One static library per module: sources src/<name>/*.cpp, headers include/anatomirror/<name>/.
function(anatomirror_module name)
  cmake_parse_arguments(ARG "" "" "PUBLIC;PRIVATE" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/src/${name}/*.cpp")
  add_library(anatomirror_${name} STATIC ${sources})
  target_include_directories(anatomirror_${name}
    PUBLIC "${CMAKE_SOURCE_DIR}/include"
    PRIVATE "${CMAKE_SOURCE_DIR}/src")
  target_link_libraries(anatomirror_${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  target_compile_definitions(anatomirror_${name} PRIVATE ANATOMIRROR_VERSION="${PROJECT_VERSION}")
endfunction()
