cmake_minimum_required(VERSION 3.22)
# C as well as CXX: PCL's VTK config needs MPI's C component (docs/development.md, "Build notes").
project(keyshape VERSION 0.1.0 LANGUAGES C CXX)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(KeyshapeDefaults)

option(KEYSHAPE_BUILD_TESTS "Build the GoogleTest suites" ON)
option(KEYSHAPE_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (clang, KEYSHAPE_SANITIZE=fuzzer)" OFF)
option(KEYSHAPE_WERROR "Treat warnings as errors (on in CI)" OFF)
# Sanitized builds (CMakePresets.json: asan, tsan, fuzz), for every target of the build, tests included.
#   address   AddressSanitizer + UndefinedBehaviorSanitizer, any error fatal
#   thread    ThreadSanitizer
#   fuzzer    libFuzzer targets (clang) with ASan + UBSan: tests/fuzz/
set(KEYSHAPE_SANITIZE "" CACHE STRING "Build with sanitizers: address, thread or fuzzer (empty: none)")
if(KEYSHAPE_SANITIZE STREQUAL "address")
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(KEYSHAPE_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(KEYSHAPE_SANITIZE STREQUAL "fuzzer")
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "KEYSHAPE_SANITIZE=fuzzer needs clang (cmake --preset fuzz)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(NOT KEYSHAPE_SANITIZE STREQUAL "")
  message(FATAL_ERROR "KEYSHAPE_SANITIZE is address, thread, fuzzer or empty, not '${KEYSHAPE_SANITIZE}'")
endif()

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
if(KEYSHAPE_BUILD_FUZZERS)
  if(NOT KEYSHAPE_SANITIZE STREQUAL "fuzzer")
    message(FATAL_ERROR "KEYSHAPE_BUILD_FUZZERS needs KEYSHAPE_SANITIZE=fuzzer (cmake --preset fuzz)")
  endif()
  add_subdirectory(tests/fuzz)
endif()
