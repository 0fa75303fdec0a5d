find_package(Torch REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core)

# A shared library, so a planner links keyshape::infer alone: LibTorch, and PCL and OctoMap behind the two parts of
# label and voxelize it needs (the frame's segmentation, the observation encoding), stay private to it. It holds what
# a planner needs and nothing else: evaluation lives in tools/eval (docs/architecture.md).
add_library(keyshape_infer SHARED
  Bundle.cpp
  ModelInfo.cpp
  Perceive.cpp
)
add_library(keyshape::infer ALIAS keyshape_infer)
keyshape_target_defaults(keyshape_infer)
set_target_properties(keyshape_infer PROPERTIES EXPORT_NAME infer VERSION ${PROJECT_VERSION} SOVERSION 0)
target_include_directories(keyshape_infer PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include/keyshape>)
target_link_libraries(keyshape_infer
  PUBLIC Eigen3::Eigen opencv_core
  PRIVATE keyshape::datasets keyshape::label_segment keyshape::voxelize_observe
          nlohmann_json::nlohmann_json ${TORCH_LIBRARIES})
target_include_directories(keyshape_infer SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
# A sanitized library needs its sanitizer's runtime first in every program that links it: the installed target
# carries the flag to its users (the example planner of Package.TheExamplePlannerBuilds... under tools/sanitize asan).
if(KEYSHAPE_SANITIZE STREQUAL "address")
  target_link_options(keyshape_infer INTERFACE -fsanitize=address,undefined)
elseif(KEYSHAPE_SANITIZE STREQUAL "thread")
  target_link_options(keyshape_infer INTERFACE -fsanitize=thread)
endif()

# find_package(keyshape) after `cmake --install build --prefix P`: the target keyshape::infer.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS keyshape_infer EXPORT keyshapeTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION include/keyshape)
install(FILES Bundle.hpp ModelInfo.hpp Perceive.hpp DESTINATION include/keyshape/infer)
install(FILES ${PROJECT_SOURCE_DIR}/datasets/Camera.hpp ${PROJECT_SOURCE_DIR}/datasets/Mesh.hpp ${PROJECT_SOURCE_DIR}/datasets/Progress.hpp
        DESTINATION include/keyshape/datasets)
install(EXPORT keyshapeTargets NAMESPACE keyshape:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/keyshape)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/keyshapeConfig.cmake.in
  ${PROJECT_BINARY_DIR}/keyshapeConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/keyshape)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/keyshapeConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/keyshapeConfig.cmake ${PROJECT_BINARY_DIR}/keyshapeConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/keyshape)
