cmake_minimum_required(VERSION 3.22)
# C as well as CXX: PCL's VTK config needs MPI's C component (see DESIGN.md build notes).
project(keyshape VERSION 0.1.0 LANGUAGES C CXX)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(KeyshapeDefaults)

option(KEYSHAPE_BUILD_TESTS "Build the GoogleTest suites" ON)
option(KEYSHAPE_WERROR "Treat warnings as errors (on in CI)" OFF)

# The binary lands at build/keyshape, so the README and tests can name it.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# The stage libraries are static, folded into the shared keyshape_infer that planners link: position independent.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_INSTALL_RPATH "$ORIGIN/../lib")


add_subdirectory(datasets)
add_subdirectory(reconstruct)
add_subdirectory(label)
add_subdirectory(voxelize)
add_subdirectory(train)
add_subdirectory(infer)
add_subdirectory(tools)

if(KEYSHAPE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
