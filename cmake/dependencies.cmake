# Third-party packages beyond the core set, all from Debian (scripts/install-deps.sh).

# OpenGL through GLVND (libOpenGL + libEGL): headless EGL (surfaceless Mesa) and GLFW windows.
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
find_package(glfw3 3.3 REQUIRED)
find_package(TinyGLTF REQUIRED)

# Dear ImGui: Debian ships a static library with the GLFW and OpenGL 3 backends, pkg-config only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)

# OpenCV: Debian's per-module -dev packages carry no CMake config (that is in the libopencv-dev
# metapackage, which pulls VTK, Qt and GDAL); find the modules we use by hand.
find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
foreach(module core imgproc imgcodecs videoio)
  find_library(OPENCV_${module}_LIBRARY opencv_${module} REQUIRED)
  add_library(opencv::${module} UNKNOWN IMPORTED)
  set_target_properties(opencv::${module} PROPERTIES
    IMPORTED_LOCATION "${OPENCV_${module}_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${OPENCV_INCLUDE_DIR}")
endforeach()
find_package(Threads REQUIRED)
